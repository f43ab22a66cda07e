"""Exact, vectorised point-in-polygon tests and polygon rasterisation (even-odd, half-open rule).

A cell ``(x, y)`` is represented by its centre, the integer point ``(x, y)``. The crossing rule counts
an edge for the horizontal ray to the left of a point when ``min(y0, y1) <= y < max(y0, y1)`` and the
crossing lies strictly left of the point, so cells and arbitrary points use one and the same test.
"""

from __future__ import annotations

import numpy as np


def _edges(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    v = np.asarray(vertices, dtype=np.float64)
    x, y = v[:, 0], v[:, 1]
    x1, y1 = np.empty_like(x), np.empty_like(y)
    x1[:-1], x1[-1] = x[1:], x[0]
    y1[:-1], y1[-1] = y[1:], y[0]
    return x, y, x1, y1


def points_in_polygon(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """(P,) bool: which points lie inside the closed polygon ``vertices`` (V, 2)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0 or len(vertices) < 3:
        return np.zeros(pts.shape[0], dtype=bool)
    x0, y0, x1, y1 = _edges(vertices)
    px, py = pts[:, 0:1], pts[:, 1:2]
    spans = (np.minimum(y0, y1) <= py) & (py < np.maximum(y0, y1))
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
    crossings = spans & (xc < px)
    return (np.count_nonzero(crossings, axis=1) & 1).astype(bool)


def fill_polygon(vertices: np.ndarray, x_lo: int, y_lo: int, width: int, height: int) -> np.ndarray:
    """(height, width) bool: cells ``(x_lo + i, y_lo + j)`` whose centres lie inside the polygon.

    Every (edge, row) crossing toggles the inside state of the cells to its right. A closed polygon
    crosses every row an even number of times, so in row-major order (rows padded by one cell) the
    sorted toggle positions delimit alternating outside / inside runs, which ``np.repeat`` writes out
    without a per-cell accumulate.
    """
    if height <= 0 or width <= 0 or len(vertices) < 3:
        return np.zeros((max(height, 0), max(width, 0)), dtype=bool)
    x0, y0, x1, y1 = _edges(vertices)
    ys = np.arange(y_lo, y_lo + height, dtype=np.float64)[:, None]
    spans = (np.minimum(y0, y1) <= ys) & (ys < np.maximum(y0, y1))
    rows, edges = spans.nonzero()
    stride = width + 1
    if rows.size == 0:
        return np.zeros((height, width), dtype=bool)
    ey0 = y0[edges]
    xc = x0[edges] + (ys[rows, 0] - ey0) * (x1[edges] - x0[edges]) / (y1[edges] - ey0)
    # Cell x is right of the crossing iff x > xc, i.e. x >= floor(xc) + 1.
    col = np.floor(xc).astype(np.int64)
    col += 1 - x_lo
    np.maximum(col, 0, out=col)
    np.minimum(col, width, out=col)
    pos = rows * stride + col
    pos.sort()
    runs = np.empty(pos.size + 1, dtype=np.int64)
    runs[0] = pos[0]
    np.subtract(pos[1:], pos[:-1], out=runs[1:-1])
    runs[-1] = height * stride - pos[-1]
    inside = np.zeros(runs.size, dtype=bool)
    inside[1::2] = True
    return np.repeat(inside, runs).reshape(height, stride)[:, :width]
