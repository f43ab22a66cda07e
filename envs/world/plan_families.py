"""Families of procedural floor plans, each drawn from one seed.

* ``procedural-roomy``: the paper-like plans (500-1300 px, doors 70-100 px).
* ``procedural-tight``: small plans (300-500 px, at most 250k px) with doors of 16-24 px and corridors of
  20-32 px, half of them maze-like lattices whose corridors are one cell wide (20-28 px).
* ``procedural-maze``: the lattice mazes of the tight family alone.
* ``procedural``: the default mix, tight with probability ``TIGHT_FRACTION``, else roomy, so that a
  dataset built on ``procedural`` shows both.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lerobot_matt.envs.world.floorplan import FloorPlanParams, floor_plan_layout
from lerobot_matt.envs.world.maze import MazeParams, maze_layout

ROOMY = FloorPlanParams()
TIGHT_ROOMS = FloorPlanParams(
    min_side=300,
    max_side=500,
    outer_wall_px=10,
    wall_px=6,
    door_min_px=16,
    door_max_px=24,
    min_room_px=60,
    max_room_px=140,
    second_door_prob=0.3,
    corridor_prob=0.35,
    corridor_min_px=20,
    corridor_max_px=32,
)
TIGHT_MAZE = MazeParams()
TIGHT_FRACTION = 0.5
MAZE_FRACTION = 0.5


def _roomy(rng: np.random.Generator) -> np.ndarray:
    return floor_plan_layout(rng, ROOMY)[0]


def _maze(rng: np.random.Generator) -> np.ndarray:
    return maze_layout(rng, TIGHT_MAZE)


def _tight(rng: np.random.Generator) -> np.ndarray:
    return _maze(rng) if rng.random() < MAZE_FRACTION else floor_plan_layout(rng, TIGHT_ROOMS)[0]


def _mixed(rng: np.random.Generator) -> np.ndarray:
    return _tight(rng) if rng.random() < TIGHT_FRACTION else _roomy(rng)


FAMILIES: dict[str, Callable[[np.random.Generator], np.ndarray]] = {
    "procedural": _mixed,
    "procedural-roomy": _roomy,
    "procedural-tight": _tight,
    "procedural-maze": _maze,
}


def generate_family(family: str, seed: int) -> np.ndarray:
    """The free grid (H, W) bool of plan ``seed`` of ``family`` (same seed -> same plan)."""
    if family not in FAMILIES:
        raise ValueError(f"floor-plan family must be one of {sorted(FAMILIES)}, got {family!r}")
    return FAMILIES[family](np.random.default_rng(seed))
