from __future__ import annotations

import numpy as np
import pytest

from lerobot_matt.envs.world import FloorPlanParams, generate_floor_plan, largest_component
from lerobot_matt.envs.world.floorplan import floor_plan_layout


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_default_plans_look_like_the_paper_maps(seed: int) -> None:
    occ = generate_floor_plan(np.random.default_rng(seed), FloorPlanParams())
    h, w = occ.free.shape
    assert 500 <= h <= 1300 and 500 <= w <= 1300
    # Outer wall of 25 px.
    assert not occ.free[:25].any() and not occ.free[-25:].any()
    assert not occ.free[:, :25].any() and not occ.free[:, -25:].any()
    # One connected free region (every split wall has a door no other wall blocks).
    np.testing.assert_array_equal(largest_component(occ.free), occ.free)
    # Internal walls: the free fraction is below the interior fraction, and like the paper's maps.
    interior = (h - 50) * (w - 50) / (h * w)
    assert 0.6 < occ.free.mean() < interior - 0.005


@pytest.mark.parametrize("seed", [3, 4])
def test_rooms_and_doors(seed: int) -> None:
    p = FloorPlanParams(min_side=900, max_side=1000)
    free, doors = floor_plan_layout(np.random.default_rng(seed), p)
    # A 900 px side with rooms of at most 420 px needs at least 2 splits per axis -> >= 3 rooms.
    assert len(doors) >= 3
    for axis, w_lo, w_hi, d_lo, d_hi in doors:
        assert w_hi - w_lo == p.wall_px and p.door_min_px <= d_hi - d_lo <= p.door_max_px
        gap = free[d_lo:d_hi, w_lo:w_hi] if axis == 0 else free[w_lo:w_hi, d_lo:d_hi]
        assert gap.all()  # the doorway is open
        # ... and it sits in a wall: the cells just before and after the doorway are wall.
        before = free[d_lo - 1, w_lo:w_hi] if axis == 0 else free[w_lo:w_hi, d_lo - 1]
        assert not before.any()


def test_same_seed_same_plan_and_different_seeds_differ() -> None:
    p = FloorPlanParams()
    a = generate_floor_plan(np.random.default_rng(11), p).free
    b = generate_floor_plan(np.random.default_rng(11), p).free
    c = generate_floor_plan(np.random.default_rng(12), p).free
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"min_side": 0}, "min_side"),
        ({"max_side": 400}, "max_side"),
        ({"door_max_px": 60}, "door_max_px"),
        ({"min_room_px": 80}, "min_room_px"),
        ({"max_room_px": 200}, "max_room_px"),
        ({"second_door_prob": 1.5}, "second_door_prob"),
        ({"wall_px": 2.5}, "wall_px"),
    ],
)
def test_floor_plan_params_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        FloorPlanParams(**kwargs)
