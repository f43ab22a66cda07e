import itertools
import pickle

import numpy as np
import pytest

from lerobot_matt.dataset_builders.experts.params import RrtParams
from lerobot_matt.dataset_builders.experts.rrt_star import RrtStarPlanner


def _planner(grid, **kw) -> RrtStarPlanner:
    lv = grid.levels[0]
    return RrtStarPlanner(lv.valid, lv.flat, RrtParams(**kw), grid.cell)


def _assert_valid_path(grid, coarse: np.ndarray) -> None:
    fine = grid.to_fine(coarse)
    for a, b in itertools.pairwise(fine):
        assert grid.segment_valid(0, a, b)


def test_finds_path_through_door_and_is_reproducible(make_grid) -> None:
    g = make_grid("rooms")
    s, t = g.to_coarse(np.array([30.0, 30.0])), g.to_coarse(np.array([210.0, 130.0]))
    p1 = _planner(g).plan(s, t, seed=123)
    p2 = _planner(g).plan(s, t, seed=123)
    assert p1 is not None and p2 is not None
    np.testing.assert_array_equal(p1, p2)  # bit for bit
    _assert_valid_path(g, p1)
    assert np.hypot(*(p1[-1] - t)) * g.cell <= RrtParams().goal_tolerance_px + 1e-9
    # the path crosses the wall at x = 120 only through the door (y in 55..105)
    fine = g.to_fine(p1)
    ys = np.interp(120.0, fine[:, 0], fine[:, 1]) if fine[0, 0] < fine[-1, 0] else None
    assert ys is not None and 55 <= ys <= 105


def test_unreachable_goal_returns_none_and_counts(make_grid) -> None:
    g = make_grid("split")
    planner = _planner(g, max_iterations=200, retry_iterations=200)
    assert planner.plan(g.to_coarse(np.array([30.0, 30.0])), g.to_coarse(np.array([210.0, 130.0])), 5) is None
    assert planner.stats.failed == 1 and planner.stats.retried == 1 and len(planner.stats.query_ms) == 1


def test_planner_pickles_without_ompl_objects(make_grid) -> None:
    g = make_grid("rooms")
    planner = _planner(g)
    s, t = g.to_coarse(np.array([30.0, 30.0])), g.to_coarse(np.array([210.0, 130.0]))
    first = planner.plan(s, t, seed=7)  # builds the OMPL objects
    clone = pickle.loads(pickle.dumps(planner))
    again = clone.plan(s, t, seed=7)  # rebuilt lazily in the "worker"
    assert first is not None and again is not None
    np.testing.assert_array_equal(first, again)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_validity_callback_returns_python_bool(make_grid, seed: int) -> None:
    g = make_grid("rooms")
    planner = _planner(g)
    planner._lazy()
    state = planner._space.allocState()
    state[0], state[1] = float(seed * 10), 20.0
    assert type(planner._is_valid(state)) is bool
