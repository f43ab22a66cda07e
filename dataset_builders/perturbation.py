"""Recovery data: DART-style action noise, near-wall start states and stop-label repair.

The experts keep an 8 px margin from every wall, so clean rollouts never show a state near a wall, and a
learned policy that drifts there has never seen what to do. DART (Laskey et al., CoRL 2017) fixes this
by executing a perturbed action while recording the expert's *clean* action for the state actually
reached; the policy then learns to return to the expert's path. Near-wall starts add the states the
noise rarely reaches.

Noise is in normalised action units (a fraction of ``max_step`` per axis), AR(1)-correlated in time so
that it produces drifts of a few steps (white noise is averaged away by the momentum dynamics):
``n_t = rho n_(t-1) + sqrt(1 - rho^2) sigma eps_t``. Every draw comes from a Generator derived from the
episode seed, so a build stays deterministic.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from lerobot_matt.envs.world import validation as check
from lerobot_matt.envs.world.agent import footprint_collides, step_agent
from lerobot_matt.envs.world.params import AgentParams

# Labels below this norm are "stops": a planner that found no path, not a deliberate slow approach
# (the time expert holds position with commands of ~0.005).
STOP_NORM = 1e-6
# Salt of the perturbation's Generator, so it never shares a stream with the env's episode seed.
_SALT = 0xDA27


@dataclass(frozen=True)
class PerturbationConfig:
    """Recovery-data settings of a build (all off by default: plain expert rollouts).

    Attributes:
        action_noise_std: sigma of the executed-action noise per axis, normalised units (0 = off).
        action_noise_correlation: rho of the AR(1) noise in [0, 1).
        noisy_episode_fraction: share of episodes whose executed actions are perturbed; the others
            stay clean so the dataset still holds the experts' own state distribution.
        near_wall_start_fraction: share of episodes that start next to a wall (clearance between the
            footprint and ``near_wall_max_px``) with a random heading, instead of the env's spawn.
        near_wall_max_px: largest wall distance of a near-wall start [px].
    """

    action_noise_std: float = 0.0
    action_noise_correlation: float = 0.0
    noisy_episode_fraction: float = 0.0
    near_wall_start_fraction: float = 0.0
    near_wall_max_px: float = 8.0

    def __post_init__(self) -> None:
        check.each_field(self, check.non_negative, "action_noise_std", "near_wall_max_px")
        check.in_range(
            "PerturbationConfig",
            "action_noise_correlation",
            self.action_noise_correlation,
            0.0,
            1.0,
            high_open=True,
        )
        check.each_field(self, check.probability, "noisy_episode_fraction", "near_wall_start_fraction")

    @property
    def active(self) -> bool:
        return (self.action_noise_std > 0 and self.noisy_episode_fraction > 0) or (
            self.near_wall_start_fraction > 0
        )

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


# The recommended recovery settings (``build-dataset --recovery``), chosen by the ablation in
# docs/policy.md: half the episodes perturbed, drifts of a few steps, a third starting next to a wall.
RECOVERY = PerturbationConfig(
    action_noise_std=0.3,
    action_noise_correlation=0.7,
    noisy_episode_fraction=0.5,
    near_wall_start_fraction=0.3,
)


@dataclass(frozen=True)
class EpisodePerturbation:
    """What one episode gets: ``noise`` (T, 2) added to the executed actions (zeros when clean) and a
    near-wall start flag (the start itself needs the episode's map, see :func:`near_wall_start`)."""

    noisy: bool
    near_wall_start: bool
    noise: np.ndarray
    rng: np.random.Generator

    def provenance(self) -> dict[str, Any]:
        return {"noisy": self.noisy, "near_wall_start": self.near_wall_start}


def plan_episode(config: PerturbationConfig, episode_seed: int, length: int) -> EpisodePerturbation:
    """The perturbation of one episode, a pure function of the config and the episode seed."""
    rng = np.random.default_rng([int(episode_seed) % 2**63, _SALT])
    noisy = config.action_noise_std > 0 and bool(rng.random() < config.noisy_episode_fraction)
    near_wall = bool(rng.random() < config.near_wall_start_fraction)
    noise = np.zeros((length, 2), dtype=np.float64)
    if noisy:
        rho, sigma = config.action_noise_correlation, config.action_noise_std
        eps = rng.standard_normal((length, 2))
        innovation = math.sqrt(1.0 - rho * rho) * sigma
        noise[0] = sigma * eps[0]
        for t in range(1, length):
            noise[t] = rho * noise[t - 1] + innovation * eps[t]
    return EpisodePerturbation(noisy=noisy, near_wall_start=near_wall, noise=noise, rng=rng)


def near_wall_start(
    free: np.ndarray,
    dist: np.ndarray,
    reachable: np.ndarray,
    footprint_px: int,
    max_px: float,
    rng: np.random.Generator,
) -> tuple[list[float], float] | None:
    """A start pose (xy, heading) in ``reachable`` whose wall distance is in (footprint/2, max_px] and
    whose footprint is free; None when the map has no such cell."""
    lo = footprint_px / 2.0 + 0.5
    ys, xs = np.nonzero(reachable & (dist > lo) & (dist <= max_px))
    if len(xs) == 0:
        return None
    for i in rng.permutation(len(xs))[:64]:
        xy = (float(xs[i]), float(ys[i]))
        theta = float(rng.uniform(-math.pi, math.pi))
        if not footprint_collides([xy], theta, free, footprint_px):
            return [xy[0], xy[1]], theta
    return None


def repair_stop_labels(actions: np.ndarray) -> tuple[np.ndarray, int, int]:
    """Replace each stop label by the expert's next non-stop label of the episode (what it commands once
    it has a path again). Returns (repaired actions, number repaired, number of trailing stop frames
    that have no later label and must be dropped)."""
    out = np.array(actions, copy=True)
    stop = np.linalg.norm(out, axis=1) < STOP_NORM
    if not stop.any():
        return out, 0, 0
    nxt = -1
    repaired = 0
    for t in range(len(out) - 1, -1, -1):
        if not stop[t]:
            nxt = t
        elif nxt >= 0:
            out[t] = out[nxt]
            repaired += 1
    trailing = int(len(out) - 1 - np.flatnonzero(~stop)[-1]) if (~stop).any() else len(out)
    return out, repaired, trailing


def _collides(
    pose: np.ndarray, velocity: np.ndarray, label: np.ndarray, free: np.ndarray, agent: AgentParams
) -> bool:
    return step_agent(pose, velocity, np.asarray(label) * agent.max_step, free, agent).collided


def make_repairs_safe(
    labels: np.ndarray,
    repaired: np.ndarray,
    states: list[tuple[np.ndarray, np.ndarray]],
    free: np.ndarray,
    agent: AgentParams,
) -> np.ndarray:
    """A repaired stop label is a command from a later state; where it would move the agent into a wall
    from its own state, take the largest of its halves (1/2, 1/4, 1/8) that does not, else the full
    brake (v' = 0). ``repaired`` (T,) marks the repaired frames; the others are left as they are."""
    out = np.array(labels, copy=True)
    m = agent.momentum
    for t in np.flatnonzero(repaired):
        pose, velocity = states[t]
        if not _collides(pose, velocity, out[t], free, agent):
            continue
        brake = np.clip(-m * np.asarray(velocity) / ((1.0 - m) * agent.max_step), -1.0, 1.0)
        candidates = [out[t] * 0.5**k for k in (1, 2, 3)] + [brake]
        for cand in candidates:
            if float(np.linalg.norm(cand)) >= STOP_NORM and not _collides(pose, velocity, cand, free, agent):
                out[t] = cand.astype(out.dtype)
                break
    return out


def colliding_labels(
    states: list[tuple[np.ndarray, np.ndarray]], labels: np.ndarray, free: np.ndarray, agent: AgentParams
) -> int:
    """How many stored labels (normalised, after the stop repair) would move the agent into a wall if
    executed from the recorded state (pose, velocity) with the env's own dynamics. A label is what the
    policy learns to do in that state, so on a recovery dataset this should be 0."""
    return sum(
        _collides(pose, velocity, label, free, agent)
        for (pose, velocity), label in zip(states, labels, strict=True)
    )
