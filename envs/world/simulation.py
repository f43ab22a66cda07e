"""Episode reset and step of the world: agent -> targets -> FoV -> sensor -> Kalman filters -> sets.

Pure functions over a ``WorldState`` (mutated in place by ``step_world``) plus the static map and the
frozen parameters; all randomness comes from generators derived from the episode seed exactly like the
reference (``SeedSequence(seed).spawn(3)`` -> spawn / observation noise / target motion).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lerobot_matt.envs.world import kalman
from lerobot_matt.envs.world.agent import footprint_collides, step_agent
from lerobot_matt.envs.world.fov import compute_fov, ray_padding
from lerobot_matt.envs.world.occupancy import OccupancyMap
from lerobot_matt.envs.world.params import WorldParams
from lerobot_matt.envs.world.raster import points_in_polygon
from lerobot_matt.envs.world.state import WorldState
from lerobot_matt.envs.world.targets import TargetNoise, draw_sigmas, sample_spawn, step_targets

_HIST_MIN = 1024


@dataclass(frozen=True)
class StepResult:
    """What a step changed beyond the state: ``terminated`` (collision in ``terminate`` mode)."""

    terminated: bool


def _check_xy(name: str, xy: np.ndarray, occ: OccupancyMap) -> None:
    if not np.all(np.isfinite(xy)):
        raise ValueError(f"{name} must be finite, got {xy.tolist()!r}")
    cx, cy = int(np.rint(xy[0])), int(np.rint(xy[1]))
    if not (0 <= cx < occ.width and 0 <= cy < occ.height) or not occ.free[cy, cx]:
        raise ValueError(f"{name} must be a free cell of map {occ.name!r}, got {xy.tolist()!r}")


def _as_xy(name: str, value: object, n: int | None = None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} must be numeric, got {value!r}") from e
    shape = (2,) if n is None else (n, 2)
    if (n is None and arr.shape != shape) or (n is not None and (arr.ndim != 2 or arr.shape[1] != 2)):
        raise ValueError(f"{name} must have shape {shape if n is None else '(N, 2)'}, got {arr.shape}")
    return arr


def reset_world(
    occ: OccupancyMap,
    params: WorldParams,
    seed: int,
    num_targets: int | None = None,
    robot_xy: object = None,
    robot_th: float | None = None,
    targets_xy: object = None,
) -> WorldState:
    """A fresh episode. Overrides are validated first; on a bad value nothing is created."""
    k = params.n_slots
    rxy = None
    if robot_xy is not None:
        rxy = _as_xy("robot_xy", robot_xy)
        _check_xy("robot_xy", rxy, occ)
        if footprint_collides(
            rxy[None], 0.0 if robot_th is None else float(robot_th), occ.free, params.agent.footprint_px
        ):
            raise ValueError(f"robot_xy {rxy.tolist()!r}: the agent footprint hits an obstacle")
    if robot_th is not None and not math.isfinite(float(robot_th)):
        raise ValueError(f"robot_th must be finite, got {robot_th!r}")
    txy = None
    if targets_xy is not None:
        txy = _as_xy("targets_xy", targets_xy, n=-1)
        if txy.shape[0] > k:
            raise ValueError(f"targets_xy has {txy.shape[0]} targets, more than n_slots = {k}")
        for j, p in enumerate(txy):
            _check_xy(f"targets_xy[{j}]", p, occ)
        if num_targets is not None and num_targets != txy.shape[0]:
            raise ValueError(f"num_targets = {num_targets!r} disagrees with len(targets_xy) = {txy.shape[0]}")
    if num_targets is not None and (
        isinstance(num_targets, bool)
        or not isinstance(num_targets, int | np.integer)
        or not 0 <= num_targets <= k
    ):
        raise ValueError(f"num_targets must be an int in [0, n_slots = {k}], got {num_targets!r}")

    ss_spawn, ss_obs, ss_motion = np.random.SeedSequence(seed).spawn(3)
    rng = np.random.default_rng(ss_spawn)
    spawn = sample_spawn(
        rng,
        occ,
        params.agent,
        params.targets,
        num_targets=None if num_targets is None else int(num_targets),
        robot_xy=rxy,
        robot_th=None if robot_th is None else float(robot_th),
    )
    target_pos = spawn.targets if txy is None else txy.copy()
    n = target_pos.shape[0]
    # Float32 like the reference walker (exactly representable in the float64 state).
    target_pos = target_pos.astype(np.float32).astype(np.float64)
    sigma = draw_sigmas(rng, n, params.targets)
    mu, cov = kalman.prior(params.kalman, k, occ.width, occ.height)
    h, w = occ.height, occ.width
    pad = world_padding(params)
    hp, wp = h + 2 * pad, w + 2 * pad
    state = WorldState(
        step=0,
        pose=spawn.robot.astype(np.float64),
        velocity=np.zeros(2),
        frozen=False,
        collided=False,
        pad=pad,
        known_padded=np.zeros((hp, wp), dtype=bool),
        visits_padded=np.zeros((hp, wp), dtype=np.int32),
        fov_padded=np.zeros((hp, wp), dtype=bool),
        fov_rays=np.zeros((params.fov.n_rays, 2)),
        n_targets=n,
        target_pos=target_pos,
        target_sigma=sigma,
        mu=mu,
        cov=cov,
        detected_now=np.zeros(k, dtype=bool),
        detected=np.zeros(k, dtype=bool),
        lost_now=np.zeros(k, dtype=bool),
        ever_detected=np.zeros(k, dtype=bool),
        last_detection_step=np.full(k, -1, dtype=np.int64),
        fov_polygon=np.zeros((0, 2)),
        fov_bbox=(0, 0, 0, 0),
        visit_hist=np.zeros(_HIST_MIN, dtype=np.int64),
        known_count=0,
        target_noise=TargetNoise.create([np.random.default_rng(c) for c in ss_motion.spawn(n)], sigma),
        noise_rng=np.random.default_rng(ss_obs),
    )
    update_fov(state, occ, params)
    return state


def world_padding(params: WorldParams) -> int:
    """Zero border of the padded grids: covers every ray sample and the ego map's half-diagonal
    around any on-map agent."""
    half = params.ego.size * params.ego.px_per_cell / 2
    return max(ray_padding(params.fov), math.ceil(half * math.sqrt(2)) + 2)


def update_fov(state: WorldState, occ: OccupancyMap, params: WorldParams) -> None:
    """Recompute the FoV at the current pose and fold it into fov_mask / known / visits (bbox only)."""
    p = state.pad
    fov = compute_fov(state.pose, occ.padded_free(p), p, params.fov)
    ox0, oy0, ox1, oy1 = state.fov_bbox
    state.fov_padded[oy0 + p : oy1 + p, ox0 + p : ox1 + p] = False
    x0, y0, x1, y1 = fov.bbox
    m = fov.mask
    state.fov_rays = fov.rays
    state.fov_polygon = fov.polygon
    state.fov_bbox = fov.bbox
    if m.size == 0:
        return
    win = (slice(y0 + p, y1 + p), slice(x0 + p, x1 + p))
    state.fov_padded[win] = m
    known = state.known_padded[win]
    new_known = m & occ.free[y0:y1, x0:x1] & ~known
    known |= new_known
    state.known_count += int(np.count_nonzero(new_known))
    vbox = state.visits_padded[win]
    old = vbox[m]
    if old.size:
        top = int(old.max()) + 2
        if state.visit_hist.size < top:
            grown = np.zeros(max(top, 2 * state.visit_hist.size), dtype=np.int64)
            grown[: state.visit_hist.size] = state.visit_hist
            state.visit_hist = grown
        moved = np.bincount(old, minlength=state.visit_hist.size)
        state.visit_hist -= moved
        state.visit_hist[1:] += moved[:-1]
        vbox += m


def step_world(state: WorldState, action: np.ndarray, occ: OccupancyMap, params: WorldParams) -> StepResult:
    """Advance one step in place (reference order): move the agent, move the targets, FoV at the new
    pose, predict every slot, update the detected ones, then the sets I+, I-, I^(D)."""
    terminated = False
    state.step += 1
    if state.frozen:
        state.collided = False
    else:
        move = step_agent(state.pose, state.velocity, action, occ.free, params.agent)
        state.pose, state.velocity, state.collided = move.pose, move.velocity, move.collided
        if move.collided and params.agent.collision_mode == "freeze":
            state.frozen = True
        elif move.collided and params.agent.collision_mode == "terminate":
            terminated = True
    n = state.n_targets
    if n:
        state.target_pos = step_targets(state.target_pos, state.target_noise, occ.free)
    update_fov(state, occ, params)

    k = state.n_slots
    inside = points_in_polygon(np.concatenate([state.target_pos, state.mu]), state.fov_polygon)
    detected_now = np.zeros(k, dtype=bool)
    detected_now[:n] = inside[:n]
    mu_in_fov = inside[n:]
    kalman.predict(state.cov, params.kalman)
    slots = np.flatnonzero(detected_now)
    if slots.size:
        z = state.target_pos[slots]
        r = params.targets.measurement_noise_std
        if r > 0:
            z = z + state.noise_rng.normal(0.0, r, size=z.shape)
        kalman.update(state.mu, state.cov, slots, z, params.kalman)
        state.last_detection_step[slots] = state.step
    lost = state.detected & ~detected_now & mu_in_fov
    state.detected = (state.detected | detected_now) & ~lost
    state.detected_now = detected_now
    state.lost_now = lost
    state.ever_detected = state.ever_detected | detected_now
    return StepResult(terminated=terminated)
