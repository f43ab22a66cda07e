from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lerobot_matt.envs.world import fill_polygon, points_in_polygon


def _crossing_test(px: float, py: float, poly: np.ndarray) -> bool:
    """Plain-Python even-odd test with the same half-open rule (an independent implementation)."""
    inside = False
    n = len(poly)
    for i in range(n):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % n]
        if min(y0, y1) <= py < max(y0, y1):
            xc = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
            if xc < px:
                inside = not inside
    return inside


def _star_polygon(rng: np.random.Generator, n: int) -> np.ndarray:
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = rng.uniform(5, 30, n)
    return np.stack([40 + r * np.cos(ang), 35 + r * np.sin(ang)], axis=1)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(3, 40))
def test_fill_matches_pointwise_test(seed: int, n: int) -> None:
    poly = _star_polygon(np.random.default_rng(seed), n)
    mask = fill_polygon(poly, 5, 3, 70, 65)
    ys, xs = np.mgrid[3:68, 5:75]
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1).astype(float)
    np.testing.assert_array_equal(mask.ravel(), points_in_polygon(pts, poly))
    sample = np.random.default_rng(seed).integers(0, pts.shape[0], 40)
    for i in sample:
        assert mask.ravel()[i] == _crossing_test(pts[i, 0], pts[i, 1], poly)


def test_points_in_polygon_square_and_window() -> None:
    sq = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    pts = np.array([[5, 5], [-1, 5], [5, 11], [9.5, 0.5], [10.5, 5]])
    np.testing.assert_array_equal(points_in_polygon(pts, sq), [True, False, False, True, False])
    full = fill_polygon(sq, 0, 0, 12, 12)
    assert full.sum() == 100  # x in 1..10, y in 0..9 (half-open rule)
    np.testing.assert_array_equal(fill_polygon(sq, 3, 2, 4, 5), full[2:7, 3:7])
    assert fill_polygon(sq, 20, 20, 5, 5).sum() == 0
    assert fill_polygon(sq, 0, 0, 0, 5).shape == (5, 0)
