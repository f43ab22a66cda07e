"""Egocentric 4-channel map: known-free, unknown-free, visit frequency, current FoV.

Sampling deliberately differs from the reference (warpAffine to 256x256 then a 2x2 INTER_AREA box mean
to 128x128): we sample the world cell nearest to the centre of each ego cell's 2x2 block, one gather
per step, so the three binary channels stay binary.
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


@lru_cache(maxsize=8)
def _offsets(size: int, px_per_cell: int) -> tuple[np.ndarray, np.ndarray]:
    """World-px offsets (along heading, across heading) of the ego cell centres, flattened row-major."""
    c = np.arange(size, dtype=np.float64) * px_per_cell + (px_per_cell - 1) / 2 - size * px_per_cell / 2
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
    c, s = math.cos(th), math.sin(th)
    wp = state.known_padded.shape[1]
    # float32 is exact here: padded indices stay far below 2**24.
    xs = du * c
    xs -= dv * s
    xs += x
    ys = du * s
    ys += dv * c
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
