"""Spawns never land in a pocket the footprint cannot leave; plans it cannot use fail loudly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lerobot_matt.envs.world import OccupancyMap, WorldParams, load_png, reset_world
from lerobot_matt.envs.world.occupancy import footprint_clearance


def _room_and_pocket(gap_px: int) -> OccupancyMap:
    """A 200 x 200 px room and a 60 x 60 px pocket joined through a ``gap_px`` wide slot in a 6 px wall."""
    free = np.zeros((220, 300), dtype=bool)
    free[10:210, 10:210] = True
    free[80:140, 216:276] = True
    free[110 - gap_px // 2 : 110 - gap_px // 2 + gap_px, 210:216] = True
    return OccupancyMap(free=free, name=f"pocket-{gap_px}")


def test_footprint_clearance_of_the_5px_agent() -> None:
    assert footprint_clearance(5) == pytest.approx(5 * np.sqrt(2) / 2 + 1)


def test_no_spawn_behind_a_gap_narrower_than_the_footprint() -> None:
    occ = _room_and_pocket(6)
    # One free region (the slot connects the pixels), but the footprint cannot pass the slot.
    assert occ.largest_component[110, 240]
    region = occ.traversable_region(5)
    assert region[110, 100] and not region[110, 240]
    params = WorldParams()
    for seed in range(40):
        ws = reset_world(occ, params, seed)
        assert ws.pose[0] < 210
        assert (ws.target_pos[:, 0] < 210).all()


def test_a_gap_the_footprint_passes_joins_the_pocket() -> None:
    assert _room_and_pocket(14).traversable_region(5)[110, 240]


def test_split_plans_spawn_in_the_largest_region() -> None:
    free = np.zeros((120, 300), dtype=bool)
    free[10:110, 10:190] = True  # the larger room
    free[10:110, 200:290] = True
    occ = OccupancyMap(free=free, name="split")
    for seed in range(20):
        assert reset_world(occ, WorldParams(), seed).pose[0] < 190


def test_a_plan_the_footprint_fits_nowhere_is_a_clear_error() -> None:
    free = np.zeros((100, 100), dtype=bool)
    for x in range(10, 90, 10):
        free[10:90, x : x + 6] = True  # 6 px corridors only
    free[10:16, 10:90] = True
    occ = OccupancyMap(free=free, name="needle-plan")
    assert not occ.traversable_region(5).any()
    with pytest.raises(ValueError, match=r"'needle-plan'.*robot.*fits nowhere"):
        reset_world(occ, WorldParams(), 0)


def test_spawn_masks_are_the_reference_ones_on_the_paper_maps(shared_maps: Path) -> None:
    for name in ("evaluation_map", "train_map_0", "train_map_3"):
        occ = load_png(shared_maps / f"{name}.png")
        for clearance in (8.0, 6.0):
            np.testing.assert_array_equal(occ.spawn_mask(clearance, 5), occ.spawn_mask(clearance))
