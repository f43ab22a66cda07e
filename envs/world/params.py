"""Frozen, validated parameter dataclasses of the tracking world.

Defaults follow the paper's text where it is explicit (see ``lerobot_matt.envs.presets`` for the
``paper`` and ``reference`` presets). Every field is checked in ``__post_init__``; a bad value raises a
``ValueError`` naming the field and its value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from lerobot_matt.envs.world import validation as check

CollisionMode = Literal["block", "freeze", "terminate"]
PriorMean = Literal["map_centre", "origin"]
_COLLISION_MODES = ("block", "freeze", "terminate")
_PRIOR_MEANS = ("map_centre", "origin")


def _pair(owner: str, name: str, value: tuple[float, float]) -> None:
    if len(value) != 2:
        raise ValueError(f"{owner}.{name} must have 2 entries, got {value!r}")


@dataclass(frozen=True)
class AgentParams:
    """Single integrator with heading.

    Attributes:
        max_step: actions are clipped to ``[-max_step, max_step]`` px per axis.
        momentum: ``v = m * v_prev + (1 - m) * a``; 0 is the paper's ``p + u``, 0.5 the reference code.
        heading_smoothing: ``theta += alpha * wrap(atan2(v) - theta)``; 1 is the paper's
            ``theta = atan2(u)``, 0.3 the reference code.
        footprint_px: side of the square footprint whose 4 rotated corners are collision-checked.
        collision_mode: ``block`` rejects the move, ``freeze`` rejects it and ignores every later
            action (reference evaluation), ``terminate`` ends the episode (the paper's text).
        swept_collision: also check the straight segment of the move at 1 px spacing so a 10-14 px
            step cannot tunnel through a thin wall (the reference checks only the end pose).
        spawn_clearance: the robot spawns on cells with chamfer distance >= this to an obstacle.
    """

    max_step: float = 10.0
    momentum: float = 0.0
    heading_smoothing: float = 1.0
    footprint_px: int = 5
    collision_mode: CollisionMode = "block"
    swept_collision: bool = True
    spawn_clearance: float = 8.0

    def __post_init__(self) -> None:
        check.positive("AgentParams", "max_step", self.max_step)
        check.in_range("AgentParams", "momentum", self.momentum, 0.0, 1.0, high_open=True)
        check.in_range("AgentParams", "heading_smoothing", self.heading_smoothing, 0.0, 1.0, low_open=True)
        check.positive_int("AgentParams", "footprint_px", self.footprint_px)
        check.one_of("AgentParams", "collision_mode", self.collision_mode, _COLLISION_MODES)
        check.non_negative("AgentParams", "spawn_clearance", self.spawn_clearance)


@dataclass(frozen=True)
class FovParams:
    """Occluded field of view (reference ``SDF_RT``).

    Attributes:
        fov_rad: opening angle; the rays aim at ``n_rays`` points on the chord between the two edges.
        range_px: distance of the chord end points from the agent.
        n_rays: number of rays.
        inner_radius_px: near cut-off of the visible polygon.
        filter_angle_rad: interior polygon vertices turning by at most this angle are dropped.
    """

    fov_rad: float = 1.0
    range_px: float = 200.0
    n_rays: int = 50
    inner_radius_px: float = 10.0
    filter_angle_rad: float = 0.05

    def __post_init__(self) -> None:
        check.in_range("FovParams", "fov_rad", self.fov_rad, 0.0, math.pi, low_open=True, high_open=True)
        check.positive("FovParams", "range_px", self.range_px)
        check.int_at_least("FovParams", "n_rays", self.n_rays, 2)
        check.non_negative("FovParams", "inner_radius_px", self.inner_radius_px)
        if self.inner_radius_px >= self.range_px * math.cos(self.fov_rad / 2):
            raise ValueError(
                f"FovParams.inner_radius_px must be below the central range, got {self.inner_radius_px!r}"
            )
        check.non_negative("FovParams", "filter_angle_rad", self.filter_angle_rad)


@dataclass(frozen=True)
class TargetParams:
    """Brownian targets and the sensor.

    Attributes:
        min_targets, max_targets: the number of targets is drawn uniformly from this range.
        random_sigma: True draws (w_x, w_y) ~ U[sigma_low, sigma_high] per episode (paper);
            False uses ``fixed_sigma`` (reference: (0.8, 1.2)).
        measurement_noise_std: std of the Gaussian measurement noise per axis (paper 0.05, reference 0).
        spawn_clearance: targets spawn on cells with chamfer distance >= this.
        min_dist_robot, min_dist_targets: rejection radii of the spawn sampler.
        spawn_tries: tries of the rejection sampler before the unconstrained fallback.
    """

    min_targets: int = 3
    max_targets: int = 6
    random_sigma: bool = True
    sigma_low: float = 0.8
    sigma_high: float = 1.2
    fixed_sigma: tuple[float, float] = (0.8, 1.2)
    measurement_noise_std: float = 0.05
    spawn_clearance: float = 6.0
    min_dist_robot: float = 60.0
    min_dist_targets: float = 40.0
    spawn_tries: int = 5000

    def __post_init__(self) -> None:
        check.each_field(self, check.positive_int, "min_targets", "max_targets", "spawn_tries")
        if self.max_targets < self.min_targets:
            raise ValueError(
                f"TargetParams.max_targets must be >= min_targets ({self.min_targets}), "
                f"got {self.max_targets!r}"
            )
        check.each_field(self, check.non_negative, "sigma_low", "sigma_high")
        if self.sigma_high < self.sigma_low:
            raise ValueError(
                f"TargetParams.sigma_high must be >= sigma_low ({self.sigma_low}), got {self.sigma_high!r}"
            )
        _pair("TargetParams", "fixed_sigma", self.fixed_sigma)
        for v in self.fixed_sigma:
            check.non_negative("TargetParams", "fixed_sigma", v)
        check.each_field(
            self,
            check.non_negative,
            "measurement_noise_std",
            "spawn_clearance",
            "min_dist_robot",
            "min_dist_targets",
        )


@dataclass(frozen=True)
class KalmanParams:
    """Per-slot Kalman filter (A = H = I) and the undetected-slot representation.

    Attributes:
        process_noise: diagonal of the hypothesised W_hat [px^2].
        measurement_noise: R_hat = measurement_noise * I [px^2] (reference 0.25).
        prior_mean: ``map_centre`` (reference) or ``origin``.
        prior_cov: diagonal of P0 [px^2] (reference (300^2, 200^2)).
        sigma_bar_px: the undetected representation Sigma_bar = sigma_bar_px^2 * I.
    """

    process_noise: tuple[float, float] = (90.0, 40.0)
    measurement_noise: float = 0.25
    prior_mean: PriorMean = "map_centre"
    prior_cov: tuple[float, float] = (90000.0, 40000.0)
    sigma_bar_px: float = 250.0

    def __post_init__(self) -> None:
        _pair("KalmanParams", "process_noise", self.process_noise)
        for v in self.process_noise:
            check.non_negative("KalmanParams", "process_noise", v)
        check.positive("KalmanParams", "measurement_noise", self.measurement_noise)
        check.one_of("KalmanParams", "prior_mean", self.prior_mean, _PRIOR_MEANS)
        _pair("KalmanParams", "prior_cov", self.prior_cov)
        for v in self.prior_cov:
            check.positive("KalmanParams", "prior_cov", v)
        check.positive("KalmanParams", "sigma_bar_px", self.sigma_bar_px)


@dataclass(frozen=True)
class EgoMapParams:
    """Egocentric map: ``size x size`` cells of ``px_per_cell`` world px, centred, heading to +x.

    Attributes:
        size: cells per side (128).
        px_per_cell: world px per cell (2, so the map covers 256 x 256 px).
        visit_percentile: visits are normalised by this percentile of the positive visit counts.
    """

    size: int = 128
    px_per_cell: int = 2
    visit_percentile: float = 99.0

    def __post_init__(self) -> None:
        check.each_field(self, check.positive_int, "size", "px_per_cell")
        check.in_range("EgoMapParams", "visit_percentile", self.visit_percentile, 0.0, 100.0, low_open=True)


@dataclass(frozen=True)
class WorldParams:
    """All world parameters; ``n_slots`` = K target slots (K >= max_targets)."""

    agent: AgentParams = field(default_factory=AgentParams)
    fov: FovParams = field(default_factory=FovParams)
    targets: TargetParams = field(default_factory=TargetParams)
    kalman: KalmanParams = field(default_factory=KalmanParams)
    ego: EgoMapParams = field(default_factory=EgoMapParams)
    n_slots: int = 6

    def __post_init__(self) -> None:
        check.nested_dataclasses(self)
        check.positive_int("WorldParams", "n_slots", self.n_slots)
        if self.n_slots < self.targets.max_targets:
            raise ValueError(
                f"WorldParams.n_slots must be >= targets.max_targets ({self.targets.max_targets}), "
                f"got {self.n_slots!r}"
            )
