"""Spawning (the reference RNG protocol) and Brownian motion of the targets."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lerobot_matt.envs.world.occupancy import OccupancyMap
from lerobot_matt.envs.world.params import AgentParams, TargetParams

# The reference's planning grid (dist >= 3) is where unconstrained fallback target spawns go.
_FALLBACK_CLEARANCE = 3.0


@dataclass(frozen=True)
class Spawn:
    """Robot pose (x, y, theta) and the true target positions (N, 2) float64."""

    robot: np.ndarray
    targets: np.ndarray


def _cells(
    mask: np.ndarray, what: str, occ: OccupancyMap, clearance: float, footprint_px: int
) -> tuple[np.ndarray, np.ndarray]:
    ys, xs = np.nonzero(mask)
    if xs.size == 0:
        where = (
            "the footprint fits nowhere: every passage is narrower than it"
            if not occ.traversable_region(footprint_px).any()
            else "in the largest region it can travel"
        )
        raise ValueError(
            f"map {occ.name!r} has no room for the {what} spawns: no cell with clearance >= {clearance:g} px "
            f"for the {footprint_px} px footprint ({where})"
        )
    return xs, ys


def sample_spawn(
    rng: np.random.Generator,
    occ: OccupancyMap,
    agent: AgentParams,
    targets: TargetParams,
    num_targets: int | None = None,
    robot_xy: np.ndarray | None = None,
    robot_th: float | None = None,
) -> Spawn:
    """The released evaluation's spawn protocol: robot cell, heading, n, rejection-sampled target cells,
    headings.

    The robot and the targets spawn in the region the agent's footprint can travel
    (``OccupancyMap.traversable_region``), never in a pocket it cannot leave; with clearances of 8 and
    6 px this equals the reference's largest free region on the paper's maps, so their spawns are
    unchanged. Overrides replace drawn values but the draws are
    still made, so the rest of the stream is unchanged.
    """
    fp = agent.footprint_px
    rx, ry = _cells(occ.spawn_mask(agent.spawn_clearance, fp), "robot", occ, agent.spawn_clearance, fp)
    i = rng.integers(0, rx.size)
    robot = np.array([float(rx[i]), float(ry[i]), float(rng.uniform(-math.pi, math.pi))])
    if robot_xy is not None:
        robot[:2] = robot_xy
    if robot_th is not None:
        robot[2] = robot_th
    n = int(rng.integers(targets.min_targets, targets.max_targets + 1))
    if num_targets is not None:
        n = num_targets
    tx, ty = _cells(occ.spawn_mask(targets.spawn_clearance, fp), "target", occ, targets.spawn_clearance, fp)
    placed: list[tuple[float, float]] = []
    tries = 0
    while len(placed) < n and tries < targets.spawn_tries:
        tries += 1
        j = rng.integers(0, tx.size)
        px, py = float(tx[j]), float(ty[j])
        if math.hypot(px - robot[0], py - robot[1]) < targets.min_dist_robot:
            continue
        if any(math.hypot(px - qx, py - qy) < targets.min_dist_targets for qx, qy in placed):
            continue
        placed.append((px, py))
    if len(placed) < n:
        # The reference's unconstrained fallback (rare: the rejection sampler failed) keeps its mask.
        fx, fy = _cells(occ.spawn_mask(_FALLBACK_CLEARANCE), "fallback target", occ, _FALLBACK_CLEARANCE, fp)
        while len(placed) < n:
            j = rng.integers(0, fx.size)
            placed.append((float(fx[j]), float(fy[j])))
    for _ in range(n):
        rng.uniform(-math.pi, math.pi)  # the reference's unused target headings
    return Spawn(robot=robot, targets=np.array(placed, dtype=np.float64).reshape(n, 2))


def draw_sigmas(rng: np.random.Generator, n: int, params: TargetParams) -> np.ndarray:
    """(N, 2) per-axis std of the random walk: one (w_x, w_y) per episode (paper) or the fixed pair."""
    if params.random_sigma:
        w = rng.uniform(params.sigma_low, params.sigma_high, size=2)
    else:
        w = np.asarray(params.fixed_sigma, dtype=np.float64)
    return np.tile(w, (n, 1))


NOISE_BLOCK = 256


@dataclass
class TargetNoise:
    """Pre-drawn per-target steps: each target's generator is asked for ``3 * NOISE_BLOCK`` standard
    normals at a time, which is the same stream as ``NOISE_BLOCK`` calls of the reference's
    ``normal(0, [sx, sy, 0], size=3)``; the third (heading) column is dropped."""

    rngs: list[np.random.Generator]
    sigma: np.ndarray
    block: np.ndarray
    cursor: int

    @classmethod
    def create(cls, rngs: list[np.random.Generator], sigma: np.ndarray) -> TargetNoise:
        return cls(rngs=rngs, sigma=sigma, block=np.zeros((len(rngs), 0, 2), dtype=np.float32), cursor=0)

    def next(self) -> np.ndarray:
        """(N, 2) float32 steps of all targets for this env step."""
        if self.cursor >= self.block.shape[1]:
            n = len(self.rngs)
            z = np.empty((n, NOISE_BLOCK, 3))
            for k, rng in enumerate(self.rngs):
                z[k] = rng.standard_normal(3 * NOISE_BLOCK).reshape(NOISE_BLOCK, 3)
            self.block = (0.0 + z[:, :, :2] * self.sigma[:, None, :]).astype(np.float32)
            self.cursor = 0
        out = self.block[:, self.cursor]
        self.cursor += 1
        return out


def step_targets(pos: np.ndarray, noise: TargetNoise, free: np.ndarray) -> np.ndarray:
    """One Brownian step of every target (float32 arithmetic like the reference walker), clipped to the
    map; a move whose rounded cell is an obstacle is reverted. Returns float64 (N, 2)."""
    h, w = free.shape
    old = pos.astype(np.float32)
    new = old + noise.next()
    np.maximum(new, np.float32(0), out=new)
    np.minimum(new, np.array([w - 1, h - 1], dtype=np.float32), out=new)
    cells = np.rint(new).astype(np.int64)
    ok = free[cells[:, 1], cells[:, 0]]
    return np.where(ok[:, None], new, old).astype(np.float64)
