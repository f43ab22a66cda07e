"""Egocentric 4-channel map: known-free, unknown-free, visit frequency, current FoV.

Sampling deliberately differs from the reference (warpAffine to 256x256 then a 2x2 INTER_AREA box mean
to 128x128): we sample the world cell nearest to the centre of each ego cell's 2x2 block, one gather
per step, so the three binary channels stay binary.

``ego_axes`` is the one definition of the ego frame; ``world_to_ego`` / ``ego_cell`` / ``in_ego_crop``
invert the sampling transform (where a world point falls on the ego map, if at all).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from lerobot_matt.envs.world.occupancy import OccupancyMap
from lerobot_matt.envs.world.params import EgoMapParams
from lerobot_matt.envs.world.state import WorldState

N_CHANNELS = 4
_QUANT = np.float32(255.0)


def _cell_centres(size: int, px_per_cell: int) -> np.ndarray:
    """(size,) offsets [px] from the agent of the ego cells' centres along one ego axis: the centre of
    each cell's block of ``px_per_cell`` world cells (world cell k spans [k - 0.5, k + 0.5))."""
    return np.arange(size, dtype=np.float64) * px_per_cell + (px_per_cell - 1) / 2 - size * px_per_cell / 2


def ego_axes(theta: float) -> tuple[float, float, float, float]:
    """World components (ux, uy, vx, vy) of the ego axes at heading ``theta``: u (+column) along the
    heading, v (+row) 90 degrees from it toward +y. The ego point (along, across) of a pose is the
    world point ``pose.xy + along * u + across * v``."""
    c, s = math.cos(theta), math.sin(theta)
    return c, s, -s, c


def world_to_ego(pose: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(..., 2) ego offsets (along, across) [px] of the world points ``xy`` (..., 2) seen from ``pose``
    (..., 3): the inverse of the transform ``build_ego_map`` samples the world with (u, v orthonormal,
    so along = d . u, across = d . v)."""
    pose = np.asarray(pose, dtype=np.float64)
    d = np.asarray(xy, dtype=np.float64) - pose[..., :2]
    # math.cos / sin per pose, as build_ego_map: numpy's vectorised ones may differ in the last bit.
    axes = np.array([ego_axes(float(t)) for t in pose[..., 2].ravel()]).reshape(*pose.shape[:-1], 4)
    along = d[..., 0] * axes[..., 0] + d[..., 1] * axes[..., 1]
    across = d[..., 0] * axes[..., 2] + d[..., 1] * axes[..., 3]
    return np.stack([along, across], axis=-1)


def ego_cell(pose: np.ndarray, xy: np.ndarray, params: EgoMapParams) -> np.ndarray:
    """(..., 2) int64 (row, column) of the ego cell whose block holds each world point ``xy`` seen from
    ``pose``; outside [0, size) when the point is off the ego map. The cells tile
    [c_0 - px_per_cell / 2, c_last + px_per_cell / 2) per axis (``_cell_centres``: [-128.5, 127.5) px
    by default). Exact up to the env's float32 rounding of the sampled positions."""
    ppc = params.px_per_cell
    low = float(_cell_centres(params.size, ppc)[0]) - ppc / 2
    index = np.floor((world_to_ego(pose, xy) - low) / ppc).astype(np.int64)
    return index[..., ::-1]  # (along, across) -> (row = across, column = along)


def in_ego_crop(pose: np.ndarray, xy: np.ndarray, params: EgoMapParams) -> np.ndarray:
    """(...) bool: the world points ``xy`` lie on the ego map of ``pose`` (see ``ego_cell``)."""
    cell = ego_cell(pose, xy, params)
    return np.all((cell >= 0) & (cell < params.size), axis=-1)


@lru_cache(maxsize=8)
def _offsets(size: int, px_per_cell: int) -> tuple[np.ndarray, np.ndarray]:
    """World-px offsets (along heading, across heading) of the ego cell centres, flattened row-major."""
    c = _cell_centres(size, px_per_cell)
    du = np.broadcast_to(c[None, :], (size, size)).ravel().astype(np.float32)
    dv = np.broadcast_to(c[:, None], (size, size)).ravel().astype(np.float32)
    du.setflags(write=False)
    dv.setflags(write=False)
    return du, dv


def visit_scale(visit_hist: np.ndarray, percentile: float) -> float:
    """``max(1, percentile(visits[visits > 0]))`` with numpy's linear interpolation, from the histogram
    ``visit_hist[c]`` = number of cells visited exactly c times (entry 0 is ignored)."""
    cum = visit_hist[1:].cumsum()
    n = int(cum[-1]) if cum.size else 0
    if n == 0:
        return 1.0
    rank = percentile / 100.0 * (n - 1)
    lo = math.floor(rank)
    hi = min(lo + 1, n - 1)
    v_lo, v_hi = 1 + cum.searchsorted([lo, hi], side="right")
    return max(1.0, float(v_lo) + (rank - lo) * float(v_hi - v_lo))


def build_ego_map(
    state: WorldState, occ: OccupancyMap, params: EgoMapParams, out: np.ndarray | None = None
) -> np.ndarray:
    """(4, size, size) float32 in [0, 1], centred on the agent and rotated so its heading points to +x
    (ego column index). Obstacles and off-map cells are 0 in every channel. The visit channel is
    ``visits / p99`` clipped to 1 and floored to a multiple of 1/255 (lossless as uint8)."""
    size = params.size
    if out is None:
        out = np.empty((N_CHANNELS, size, size), dtype=np.float32)
    du, dv = _offsets(size, params.px_per_cell)
    p = state.pad
    x, y, th = float(state.pose[0]) + p, float(state.pose[1]) + p, float(state.pose[2])
    ux, uy, vx, vy = ego_axes(th)
    wp = state.known_padded.shape[1]
    # float32 is exact here: padded indices stay far below 2**24.
    xs = du * ux
    xs += dv * vx
    xs += x
    ys = du * uy
    ys += dv * vy
    ys += y
    np.rint(xs, out=xs)
    np.rint(ys, out=ys)
    ys *= wp
    ys += xs
    idx = ys.astype(np.intp)
    free = occ.padded_free(p).reshape(-1).take(idx)
    known = state.known_padded.reshape(-1).take(idx)
    planes = out.reshape(N_CHANNELS, -1)
    planes[0] = known  # known cells are always free
    np.greater(free, known, out=planes[1], casting="unsafe")
    np.logical_and(state.fov_padded.reshape(-1).take(idx), free, out=planes[3], casting="unsafe")
    scale = visit_scale(state.visit_hist, params.visit_percentile)
    # A lookup table over all visit counts (the histogram covers them): level k = min(255, floor(255 v /
    # scale)) in float64, so it does not depend on float32 rounding, then k / 255 as float32.
    levels = np.arange(state.visit_hist.size) * (255.0 / scale)
    np.minimum(levels, 255.0, out=levels)
    np.floor(levels, out=levels)
    lut = levels.astype(np.float32)
    lut /= _QUANT
    np.multiply(lut.take(state.visits_padded.reshape(-1).take(idx)), free, out=planes[2])
    return out
