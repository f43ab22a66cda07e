import dataclasses

import numpy as np
import pytest

from lerobot_matt.dataset_builders.experts import ExpertParams
from lerobot_matt.dataset_builders.experts.grid import PlanningGrid, choose_cell
from lerobot_matt.dataset_builders.experts.grid_planner import GridPathPlanner
from lerobot_matt.envs.world import load_map

from .conftest import FIXED_MARGIN


def test_valid_cells_keep_footprint_plus_margin_clearance(make_grid) -> None:
    g: PlanningGrid = make_grid("rooms", FIXED_MARGIN)
    lv = g.levels[0]
    assert lv.clearance == g.params.footprint_radius + g.params.safety_margin
    ys, xs = np.nonzero(lv.valid)
    # every fine pixel of every valid coarse cell has the clearance
    for cx, cy in zip(xs[::7], ys[::7], strict=True):
        block = g.dist[cy * g.cell : (cy + 1) * g.cell, cx * g.cell : (cx + 1) * g.cell]
        assert block.min() >= lv.clearance


def test_relaxed_levels_are_supersets(make_grid) -> None:
    g = make_grid("gap", FIXED_MARGIN)
    for a, b in zip(g.levels[:-1], g.levels[1:], strict=True):
        assert not (a.valid & ~b.valid).any()
        assert b.valid.sum() > a.valid.sum()


def test_components_door_vs_split(make_grid) -> None:
    rooms, split = make_grid("rooms"), make_grid("split")
    left, right = np.array([40.0, 80.0]), np.array([200.0, 80.0])
    assert rooms.component(0, left) == rooms.component(0, right) != 0
    assert split.component(0, left) != split.component(0, right)


def test_narrow_gap_connects_only_on_relaxed_levels(make_grid) -> None:
    g = make_grid("gap", FIXED_MARGIN)
    left, right = np.array([40.0, 80.0]), np.array([200.0, 80.0])
    assert g.component(0, left) != g.component(0, right)
    assert g.component(len(g.levels) - 1, left) == g.component(len(g.levels) - 1, right)


def test_nearest_valid_and_segments(make_grid) -> None:
    g = make_grid("rooms")
    wall = np.array([120.0, 20.0])  # inside the dividing wall
    assert not g.is_valid(0, wall)
    near, d = g.nearest_valid(0, wall)
    assert g.is_valid(0, near) and d < 30
    assert g.segment_valid(0, np.array([40.0, 80.0]), np.array([200.0, 80.0]))  # through the door
    assert not g.segment_valid(0, np.array([40.0, 30.0]), np.array([200.0, 30.0]))  # through the wall
    assert not g.line_of_sight(np.array([40.0, 30.0]), np.array([200.0, 30.0]))


def test_adaptive_grid_is_one_footprint_level_with_a_clearance_cost(make_grid) -> None:
    g = make_grid("gap")
    assert len(g.levels) == 1 and g.levels[0].clearance == g.params.footprint_radius
    lv = g.levels[0]
    ys, xs = np.nonzero(lv.valid)
    for cx, cy in zip(xs[::5], ys[::5], strict=True):
        block = g.dist[cy * g.cell : (cy + 1) * g.cell, cx * g.cell : (cx + 1) * g.cell]
        assert block.min() >= lv.clearance
    # The 18 px gap holds the footprint: one region; the cost is 1 with the full margin, higher close in.
    left, right = np.array([40.0, 80.0]), np.array([200.0, 80.0])
    assert g.component(0, left) == g.component(0, right) != 0
    assert np.isinf(lv.cost[~lv.valid]).all()
    gap = lv.cost[g.cell_of(np.array([120.0, 80.0]))[::-1]]
    room = lv.cost[g.cell_of(left)[::-1]]
    assert room == 1.0 < gap <= 1.0 + g.params.clearance_weight


def test_grid_path_keeps_to_the_middle_of_a_narrow_passage(make_grid) -> None:
    g = make_grid("gap")
    lv = g.levels[0]
    planner = GridPathPlanner(lv.valid, lv.cost, g.cell)
    s, t = g.to_coarse(np.array([40.0, 40.0])), g.to_coarse(np.array([200.0, 120.0]))
    path = planner.plan(s, t, seed=0)
    assert path is not None
    np.testing.assert_array_equal(path, planner.plan(s, t, seed=1))  # deterministic
    fine = g.to_fine(path)
    in_gap = fine[(fine[:, 0] > 116) & (fine[:, 0] < 124)]
    assert in_gap.size and np.abs(in_gap[:, 1] - 79.5).max() <= g.cell  # the gap spans y 71..88
    lengths = planner.distances(s)
    assert lengths is not None and np.isfinite(lengths[g.cell_of(np.array([200.0, 120.0]))[::-1]])
    assert planner.stats.solved == 2


def test_split_plan_goal_is_unreachable(make_grid) -> None:
    g = make_grid("split")
    lv = g.levels[0]
    planner = GridPathPlanner(lv.valid, lv.cost, g.cell)
    assert planner.plan(g.to_coarse(np.array([40.0, 80.0])), g.to_coarse(np.array([200.0, 80.0])), 0) is None
    assert planner.stats.failed == 1


@pytest.mark.parametrize(("spec", "cell"), [("procedural-tight:1", 2), ("procedural-roomy:1", 4)])
def test_cell_is_fine_on_tight_plans_and_coarse_on_roomy_ones(spec: str, cell: int) -> None:
    occ = load_map(spec)
    assert PlanningGrid(occ.free, occ.dist, ExpertParams().grid).cell == cell


def test_large_tight_plan_keeps_the_coarse_cell_only_if_no_passage_is_lost() -> None:
    occ = load_map("procedural-tight:1")
    clearance = np.asarray(occ.dist, dtype=np.float32)
    small = dataclasses.replace(ExpertParams().grid, fine_max_px=0)
    # Tight rooms with 16-24 px doors: a 4 px cell still holds every door, so it is kept.
    assert choose_cell(clearance, small) == 4
    # A 12 px door in a long wall: lost on 4 px cells unless aligned, never on 2 px cells.
    free = np.zeros((120, 200), dtype=bool)
    free[6:-6, 6:-6] = True
    free[:, 98:104] = False
    free[53:65, 98:104] = True
    from lerobot_matt.envs.world.occupancy import chamfer_distance

    assert choose_cell(chamfer_distance(free), small) == 2
