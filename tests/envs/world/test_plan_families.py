from __future__ import annotations

import itertools

import numpy as np
import pytest

from lerobot_matt.envs.world import FloorPlanParams, largest_component
from lerobot_matt.envs.world.floorplan import floor_plan_layout
from lerobot_matt.envs.world.maze import MazeParams, maze_layout
from lerobot_matt.envs.world.occupancy import chamfer_distance
from lerobot_matt.envs.world.plan_families import TIGHT_ROOMS, generate_family


def _passable_at(free: np.ndarray, clearance: float) -> bool:
    """Every cell with ``clearance`` lies in one 4-connected region: no passage narrower than twice that
    separates two parts of the plan."""
    mask = chamfer_distance(free) >= clearance
    return bool(np.array_equal(largest_component(mask), mask))


@pytest.mark.parametrize("seed", range(6))
def test_tight_plans_are_small_connected_and_never_narrower_than_16_px(seed: int) -> None:
    free = generate_family("procedural-tight", seed)
    assert free.sum() <= 250_000 and max(free.shape) <= 600
    np.testing.assert_array_equal(largest_component(free), free)
    # Doors >= 16 px: the plan stays connected at clearance 8 (a 16 px gap has centre distance 8).
    assert _passable_at(free, 8.0)


@pytest.mark.parametrize("seed", range(4))
def test_tight_plans_have_narrow_passages(seed: int) -> None:
    # ... but they are tight: at clearance 13 (26 px) they fall apart.
    assert not _passable_at(generate_family("procedural-tight", seed), 13.0)


def test_corridors_have_their_width_and_doors() -> None:
    p = TIGHT_ROOMS
    widths = []
    for seed in range(10):
        _free, doors = floor_plan_layout(np.random.default_rng(seed), p)
        for _axis, w_lo, w_hi, d_lo, d_hi in doors:
            assert w_hi - w_lo == p.wall_px and p.door_min_px <= d_hi - d_lo <= p.door_max_px
        walls = sorted({(a, lo) for a, lo, *_ in doors})
        # A corridor: two walls on one axis whose gap is wall + corridor width, free in between.
        for (a0, x0), (a1, x1) in itertools.pairwise(walls):
            gap = x1 - x0 - p.wall_px
            if a0 == a1 and p.corridor_min_px <= gap <= p.corridor_max_px:
                widths.append(gap)
    assert widths, "no corridor in 10 tight plans"


def test_maze_corridors_are_one_lattice_cell_wide() -> None:
    p = MazeParams(min_cells=5, max_cells=5, pitch_min_px=30, pitch_max_px=30, wall_px=6, loop_prob=0.0)
    free = maze_layout(np.random.default_rng(1), p)
    assert free.shape == (5 * 30 + 6, 5 * 30 + 6)
    np.testing.assert_array_equal(largest_component(free), free)
    # Lattice lines are walls except at openings; cell interiors are free.
    assert free[6:30, 6:30].all() and not free[0:6, :].any()
    # Nothing wider than one 24 px corridor: the farthest point from a wall is at a corner where two
    # openings meet (24 / 2 * sqrt 2 = 17), far below the centre of a two-cell room (27).
    assert chamfer_distance(free).max() < 17.0


@pytest.mark.parametrize(
    ("cls", "kwargs", "field"),
    [
        (FloorPlanParams, {"corridor_prob": 1.5}, "corridor_prob"),
        (FloorPlanParams, {"corridor_min_px": 30, "corridor_max_px": 20}, "corridor_max_px"),
        (FloorPlanParams, {"corridor_min_px": 0}, "corridor_min_px"),
        (MazeParams, {"min_cells": 1}, "max_cells"),
        (MazeParams, {"door_min_px": 40}, "door_min_px"),
        (MazeParams, {"loop_prob": -0.1}, "loop_prob"),
        (MazeParams, {"wall_px": 0}, "wall_px"),
    ],
)
def test_params_validation(cls: type, kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=rf"{cls.__name__}\.{field}"):
        cls(**kwargs)


def test_mixed_family_holds_both_kinds() -> None:
    sizes = [generate_family("procedural", s).sum() for s in range(12)]
    assert min(sizes) <= 250_000 < max(sizes)


def test_corridor_free_plans_keep_their_stream() -> None:
    # corridor_prob = 0 draws nothing: the default (paper-like) plans did not change.
    a, _ = floor_plan_layout(np.random.default_rng(3), FloorPlanParams())
    b, _ = floor_plan_layout(np.random.default_rng(3), FloorPlanParams(corridor_min_px=25))
    np.testing.assert_array_equal(a, b)
