"""Occluded field of view: vectorised ray casting, the visible polygon and its rasterisation.

Geometry follows the reference ``SDF_RT``: ``n_rays`` rays from the agent's (truncated) cell to points
evenly spaced on the straight chord between the two FoV edges at ``range_px``, each walked like the
reference DDA (unit steps along the major axis, increments accumulated by repeated addition, cells
rounded half-to-even) and stopped on the first obstacle or off-map cell. The polygon is
``[inner_left, ray ends..., inner_right]`` with a near cut-off at ``inner_radius_px``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lerobot_matt.envs.world.params import FovParams
from lerobot_matt.envs.world.raster import fill_polygon


@dataclass(frozen=True)
class FovResult:
    """One step's field of view.

    ``rays`` (R, 2) ray end points; ``polygon`` (V, 2) the visible region; ``bbox`` the inclusive-exclusive
    cell window ``(x_lo, y_lo, x_hi, y_hi)`` of ``mask``, which holds the visible cells in that window.
    """

    rays: np.ndarray
    polygon: np.ndarray
    bbox: tuple[int, int, int, int]
    mask: np.ndarray


def ray_padding(params: FovParams) -> int:
    """Border that every ray sample of ``cast_rays`` stays inside (the chord is within ``range_px``)."""
    return math.ceil(params.range_px) + 3


def cast_rays(pose: np.ndarray, free_padded: np.ndarray, pad: int, params: FovParams) -> np.ndarray:
    """(R, 2) float64 end points of the FoV rays from ``pose`` = (x, y, theta).

    ``free_padded`` is the free grid with ``pad`` >= ``ray_padding(params)`` obstacle cells around it,
    so an off-map cell reads as an obstacle.
    """
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    half = params.fov_rad / 2
    p1 = np.array([x + params.range_px * math.cos(th - half), y + params.range_px * math.sin(th - half)])
    p2 = np.array([x + params.range_px * math.cos(th + half), y + params.range_px * math.sin(th + half)])
    # == np.trunc(np.linspace(p1, p2, n_rays)) bit for bit, without linspace's overhead.
    aims = np.arange(params.n_rays, dtype=np.float64)[:, None] * ((p2 - p1) / (params.n_rays - 1)) + p1
    aims[-1] = p2
    np.trunc(aims, out=aims)
    x0, y0 = float(math.trunc(x)), float(math.trunc(y))
    dx, dy = aims[:, 0] - x0, aims[:, 1] - y0
    steps = np.maximum(np.abs(dx), np.abs(dy))
    n = int(steps.max())
    if n == 0:
        return aims
    safe = np.maximum(steps, 1.0)
    inc = np.empty((2, params.n_rays, n))
    inc[0, :, 0], inc[1, :, 0] = x0, y0
    inc[0, :, 1:] = (dx / safe)[:, None]
    inc[1, :, 1:] = (dy / safe)[:, None]
    # cumsum accumulates left to right, i.e. exactly like the reference's repeated `x += x_inc`.
    cells = inc.cumsum(axis=2)
    np.rint(cells, out=cells)
    cx, cy = cells[0], cells[1]
    wp = free_padded.shape[1]
    flat = cy * wp
    flat += cx
    flat += pad * wp + pad
    blocked = ~free_padded.reshape(-1).take(flat.astype(np.intp))
    blocked &= np.arange(n)[None, :] < steps[:, None]
    first = blocked.argmax(axis=1)
    rows = np.arange(params.n_rays)
    hit = blocked[rows, first]
    ends = aims.copy()
    ends[hit, 0] = cx[rows, first][hit]
    ends[hit, 1] = cy[rows, first][hit]
    return ends


def fov_polygon(pose: np.ndarray, rays: np.ndarray, params: FovParams) -> np.ndarray:
    """(V, 2) float64 visible polygon (implicitly closed) from the ray end points."""
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    half, r = params.fov_rad / 2, params.inner_radius_px
    keep = np.ones(rays.shape[0], dtype=bool)
    keep[1:] = np.any(rays[1:] != rays[:-1], axis=1)
    inner_l = (x + r * math.cos(th - half), y + r * math.sin(th - half))
    inner_r = (x + r * math.cos(th + half), y + r * math.sin(th + half))
    # The reference stores the polygon as float32 and closes it by repeating inner_left.
    kept = rays[keep]
    poly = np.empty((kept.shape[0] + 3, 2))
    poly[0], poly[1:-2], poly[-2], poly[-1] = inner_l, kept, inner_r, inner_l
    poly = poly.astype(np.float32).astype(np.float64)
    if params.filter_angle_rad > 0 and poly.shape[0] > 3:
        d_in = poly[1:-1] - poly[:-2]
        d_out = poly[2:] - poly[1:-1]
        cross = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]
        dot = np.einsum("ij,ij->i", d_in, d_out)
        turn = np.abs(np.arctan2(cross, dot))
        keep_v = np.ones(poly.shape[0], dtype=bool)
        keep_v[1:-1] = turn > params.filter_angle_rad
        poly = poly[keep_v]
    return poly[:-1]


def compute_fov(pose: np.ndarray, free_padded: np.ndarray, pad: int, params: FovParams) -> FovResult:
    """Rays, polygon and the rasterised visible cells (only inside the polygon's bounding box) on the
    padded free grid (see ``cast_rays``)."""
    h, w = free_padded.shape[0] - 2 * pad, free_padded.shape[1] - 2 * pad
    rays = cast_rays(pose, free_padded, pad, params)
    poly = fov_polygon(pose, rays, params)
    x_lo = max(math.floor(poly[:, 0].min()), 0)
    y_lo = max(math.floor(poly[:, 1].min()), 0)
    x_hi = min(math.ceil(poly[:, 0].max()) + 1, w)
    y_hi = min(math.ceil(poly[:, 1].max()) + 1, h)
    x_hi, y_hi = max(x_hi, x_lo), max(y_hi, y_lo)
    mask = fill_polygon(poly, x_lo, y_lo, x_hi - x_lo, y_hi - y_lo)
    return FovResult(rays=rays, polygon=poly, bbox=(x_lo, y_lo, x_hi, y_hi), mask=mask)
