"""RGB rendering of the tracking world (pure numpy): walls, explored area, FoV, agent, true targets and
the 2-sigma belief ellipses of the detected slots."""

from __future__ import annotations

import math

import numpy as np

from lerobot_matt.envs.world.occupancy import OccupancyMap
from lerobot_matt.envs.world.state import WorldState

WALL = np.array([30, 30, 30], dtype=np.uint8)
UNKNOWN = np.array([190, 190, 190], dtype=np.uint8)
EXPLORED = np.array([250, 250, 250], dtype=np.uint8)
FOV = np.array([255, 225, 120], dtype=np.uint8)
AGENT = np.array([220, 30, 30], dtype=np.uint8)
TARGET = np.array([20, 160, 40], dtype=np.uint8)
BELIEF = np.array([30, 80, 220], dtype=np.uint8)
LOST = np.array([150, 80, 200], dtype=np.uint8)


def _plot(img: np.ndarray, xs: np.ndarray, ys: np.ndarray, color: np.ndarray) -> None:
    h, w = img.shape[:2]
    xi, yi = np.rint(xs).astype(np.int64), np.rint(ys).astype(np.int64)
    ok = (xi >= 0) & (xi < w) & (yi >= 0) & (yi < h)
    img[yi[ok], xi[ok]] = color


def _disk(img: np.ndarray, x: float, y: float, r: float, color: np.ndarray) -> None:
    ri = math.ceil(r)
    oy, ox = np.mgrid[-ri : ri + 1, -ri : ri + 1]
    keep = ox**2 + oy**2 <= r * r
    _plot(img, x + ox[keep], y + oy[keep], color)


def _segment(img: np.ndarray, p0: tuple[float, float], p1: tuple[float, float], color: np.ndarray) -> None:
    n = max(2, math.ceil(2 * math.hypot(p1[0] - p0[0], p1[1] - p0[1])) + 1)
    t = np.linspace(0.0, 1.0, n)
    _plot(img, p0[0] + t * (p1[0] - p0[0]), p0[1] + t * (p1[1] - p0[1]), color)


def _ellipse(
    img: np.ndarray, mu: np.ndarray, cov: np.ndarray, color: np.ndarray, n_sigma: float = 2.0
) -> None:
    vals, vecs = np.linalg.eigh(cov)
    radii = n_sigma * np.sqrt(np.maximum(vals, 0.0))
    n = max(32, math.ceil(2 * math.pi * float(radii.max())))
    a = np.linspace(0.0, 2 * math.pi, n)
    pts = vecs @ (radii[:, None] * np.stack([np.cos(a), np.sin(a)]))
    _plot(img, mu[0] + pts[0], mu[1] + pts[1], color)
    _disk(img, float(mu[0]), float(mu[1]), 1.5, color)


def render_frame(state: WorldState, occ: OccupancyMap) -> np.ndarray:
    """(H, W, 3) uint8 image of the current state."""
    img = np.empty((occ.height, occ.width, 3), dtype=np.uint8)
    img[:] = WALL
    img[occ.free] = UNKNOWN
    img[state.known] = EXPLORED
    fov = state.fov_mask & occ.free
    img[fov] = (0.5 * img[fov] + 0.5 * FOV).astype(np.uint8)
    for j in range(state.n_slots):
        if state.detected[j]:
            _ellipse(img, state.mu[j], state.cov[j], BELIEF)
        elif state.lost_now[j]:
            _ellipse(img, state.mu[j], state.cov[j], LOST)
    for p in state.target_pos:
        _disk(img, float(p[0]), float(p[1]), 4.0, TARGET)
    x, y, th = (float(v) for v in state.pose)
    _disk(img, x, y, 5.0, AGENT)
    _segment(img, (x, y), (x + 14 * math.cos(th), y + 14 * math.sin(th)), AGENT)
    return img
