import numpy as np

from lerobot_matt.dataset_builders.experts.frontiers import (
    block_sum,
    coarse_maps,
    detect_frontiers,
    frontier_candidates,
    revisit_candidates,
)
from lerobot_matt.dataset_builders.experts.params import FrontierParams


def test_block_sum_pads_and_counts() -> None:
    m = np.ones((5, 7), dtype=bool)
    s = block_sum(m, 4)
    assert s.shape == (2, 2) and s.sum() == 35 and s[0, 0] == 16


def _setup(make_grid, kind: str, known_x: int):
    g = make_grid(kind)
    known = g.free.copy()
    known[:, known_x:] = False  # explored: everything left of known_x
    visits = known.astype(np.int32)
    maps = coarse_maps(g.free, known, visits, g.cell, FrontierParams().gain_radius_px)
    return g, known, maps


def test_frontier_at_known_unknown_interface_in_reachable_region(make_grid) -> None:
    g, _, maps = _setup(make_grid, "open", 100)
    reachable = g.levels[0].labels == g.component(0, np.array([40.0, 80.0]))
    fr = detect_frontiers(maps, reachable, g.cell, FrontierParams().detect_radius_px)
    _ys, xs = np.nonzero(fr)
    assert xs.size > 0
    fx = (xs + 0.5) * g.cell
    assert fx.min() >= 100 - FrontierParams().detect_radius_px - g.cell and fx.max() <= 100 + g.cell
    assert fr[~reachable].sum() == 0


def test_other_component_interface_is_not_a_frontier(make_grid) -> None:
    g, _, maps = _setup(make_grid, "split", 200)  # right room half known, unreachable from the left
    reachable = g.levels[0].labels == g.component(0, np.array([40.0, 80.0]))
    fr = detect_frontiers(maps, reachable, g.cell, FrontierParams().detect_radius_px)
    assert fr.sum() == 0


def test_candidates_prefer_gain_and_proximity(make_grid) -> None:
    g, _, maps = _setup(make_grid, "open", 100)
    reachable = g.levels[0].valid
    fr = detect_frontiers(maps, reachable, g.cell, FrontierParams().detect_radius_px)
    p = FrontierParams()
    cands = frontier_candidates(maps, fr, np.array([40.0, 80.0]), g.cell, p, tabu=[])
    assert len(cands) >= 1 and cands[0].gain_px >= p.min_gain_px
    assert cands == sorted(cands, key=lambda c: c.score)
    # a tabu mark on the best candidate moves the choice away from it
    tabu = frontier_candidates(maps, fr, np.array([40.0, 80.0]), g.cell, p, tabu=[cands[0].xy])
    assert np.hypot(*(tabu[0].xy - cands[0].xy)) > 0


def test_fully_explored_gives_no_frontier_but_revisits(make_grid) -> None:
    g = make_grid("open")
    known = g.free.copy()
    visits = known.astype(np.int32)
    visits[:, :120] = 50  # left half seen a lot
    maps = coarse_maps(g.free, known, visits, g.cell, FrontierParams().gain_radius_px)
    fr = detect_frontiers(maps, g.levels[0].valid, g.cell, FrontierParams().detect_radius_px)
    assert fr.sum() == 0
    p = FrontierParams()
    xy = np.array([60.0, 80.0])
    c = revisit_candidates(maps, g.levels[0].coords(0), xy, g.cell, p, [], np.random.default_rng(0))
    assert c and np.hypot(*(c[0].xy - xy)) >= p.revisit_min_px
    assert c[0].xy[0] > 120  # the rarely seen half
