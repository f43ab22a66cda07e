from __future__ import annotations

import math

import numpy as np
import pytest

from lerobot_matt.envs.world import FovParams, cast_rays, compute_fov, points_in_polygon


def _reference_rays(pose: np.ndarray, free: np.ndarray, p: FovParams) -> np.ndarray:
    """Plain-Python rays as released: linspace chord targets, DDA with repeated float addition."""
    h, w = free.shape
    x, y, th = pose
    half = p.fov_rad / 2
    p1 = np.array([x + p.range_px * math.cos(th - half), y + p.range_px * math.sin(th - half)])
    p2 = np.array([x + p.range_px * math.cos(th + half), y + p.range_px * math.sin(th + half)])
    out = []
    for xm, ym in np.linspace(p1, p2, p.n_rays):
        x0, y0, x1, y1 = int(x), int(y), int(xm), int(ym)
        dx, dy = x1 - x0, y1 - y0
        steps = int(max(abs(dx), abs(dy)))
        xi, yi = dx / steps if steps else 0.0, dy / steps if steps else 0.0
        cx, cy = float(x0), float(y0)
        end = (x1, y1)
        for _ in range(steps):
            rx, ry = round(cx), round(cy)
            if not (0 <= rx < w and 0 <= ry < h) or not free[ry, rx]:
                end = (rx, ry)
                break
            cx += xi
            cy += yi
        out.append(end)
    return np.array(out, dtype=np.float64)


def _padded(free: np.ndarray, pad: int) -> np.ndarray:
    out = np.zeros((free.shape[0] + 2 * pad, free.shape[1] + 2 * pad), dtype=bool)
    out[pad:-pad, pad:-pad] = free
    return out


@pytest.mark.parametrize("seed", [0, 1])
def test_rays_equal_plain_python_dda(make_box_map, seed: int) -> None:
    occ = make_box_map(width=500, height=400, walls=((200, 50, 210, 300), (300, 250, 480, 260)))
    p = FovParams()
    pad = 210
    fp = _padded(occ.free, pad)
    rng = np.random.default_rng(seed)
    ys, xs = np.nonzero(occ.spawn_mask(5.0))
    for i in rng.integers(0, xs.size, 60):
        pose = np.array([xs[i] + rng.uniform(-0.5, 0.5), ys[i] + rng.uniform(-0.5, 0.5), rng.uniform(-4, 4)])
        np.testing.assert_array_equal(cast_rays(pose, fp, pad, p), _reference_rays(pose, occ.free, p))


def test_unoccluded_area_matches_the_wedge(make_box_map) -> None:
    occ = make_box_map(width=700, height=700)
    p = FovParams()
    pad = 210
    res = compute_fov(np.array([350.0, 350.0, 0.3]), _padded(occ.free, pad), pad, p)
    # Chord targets: the polygon is the triangle-ish wedge cut at the chord and at the inner radius.
    x, y = res.polygon[:, 0], res.polygon[:, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    expected = 0.5 * math.sin(1.0) * (200**2 - 10**2)
    assert abs(area - expected) / expected < 0.01
    assert abs(res.mask.sum() - area) / area < 0.02
    # Agent cell is not visible (near cut-off), a point 100 px ahead is.
    x0, y0 = res.bbox[:2]
    ahead = (350 + 100 * math.cos(0.3), 350 + 100 * math.sin(0.3))
    assert res.mask[round(ahead[1]) - y0, round(ahead[0]) - x0]
    assert not points_in_polygon(np.array([[350.0, 350.0]]), res.polygon)[0]


def test_wall_occludes(make_box_map) -> None:
    occ = make_box_map(width=600, height=400, walls=((300, 100, 310, 300),))
    pad = 210
    res = compute_fov(np.array([200.0, 200.0, 0.0]), _padded(occ.free, pad), pad, FovParams())
    x0, y0, x1, _y1 = res.bbox
    assert x1 <= 312  # nothing behind the wall
    assert res.mask[200 - y0, 250 - x0]
    assert not points_in_polygon(np.array([[350.0, 200.0]]), res.polygon)[0]


def test_fov_at_the_map_edge_stays_in_bounds(make_box_map) -> None:
    occ = make_box_map(width=300, height=300, border=1)
    pad = 210
    res = compute_fov(np.array([3.0, 3.0, math.pi * 1.25]), _padded(occ.free, pad), pad, FovParams())
    x0, y0, x1, y1 = res.bbox
    assert 0 <= x0 <= x1 <= 300 and 0 <= y0 <= y1 <= 300
    assert res.mask.shape == (y1 - y0, x1 - x0)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"fov_rad": 0.0}, "fov_rad"),
        ({"fov_rad": -1.0}, "fov_rad"),
        ({"range_px": 0.0}, "range_px"),
        ({"range_px": float("inf")}, "range_px"),
        ({"n_rays": 1}, "n_rays"),
        ({"inner_radius_px": 500.0}, "inner_radius_px"),
    ],
)
def test_fov_params_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        FovParams(**kwargs)
