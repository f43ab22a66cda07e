import numpy as np

from lerobot_matt.dataset_builders.experts.grid import PlanningGrid


def test_valid_cells_keep_footprint_plus_margin_clearance(make_grid) -> None:
    g: PlanningGrid = make_grid("rooms")
    lv = g.levels[0]
    assert lv.clearance == g.params.footprint_radius + g.params.safety_margin
    ys, xs = np.nonzero(lv.valid)
    # every fine pixel of every valid coarse cell has the clearance
    for cx, cy in zip(xs[::7], ys[::7], strict=True):
        block = g.dist[cy * g.cell : (cy + 1) * g.cell, cx * g.cell : (cx + 1) * g.cell]
        assert block.min() >= lv.clearance


def test_relaxed_levels_are_supersets(make_grid) -> None:
    g = make_grid("gap")
    for a, b in zip(g.levels[:-1], g.levels[1:], strict=True):
        assert not (a.valid & ~b.valid).any()
        assert b.valid.sum() > a.valid.sum()


def test_components_door_vs_split(make_grid) -> None:
    rooms, split = make_grid("rooms"), make_grid("split")
    left, right = np.array([40.0, 80.0]), np.array([200.0, 80.0])
    assert rooms.component(0, left) == rooms.component(0, right) != 0
    assert split.component(0, left) != split.component(0, right)


def test_narrow_gap_connects_only_on_relaxed_levels(make_grid) -> None:
    g = make_grid("gap")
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
