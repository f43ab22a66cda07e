"""Frontier detection, clustering and scoring on coarse planning cells (pure functions on arrays).

The paper's frontier is the interface between explored free space and unexplored free space: the
explored free pixels with an unexplored free 4-neighbour. We detect it where the agent can stand:
reachable planning cells (the agent's connected region of the eroded grid) that are at least partly
explored and lie within ``detect_radius_px`` of interface pixels. (The legacy detector took any
unexplored free pixel within that radius, which on plans with thin walls includes the corridor behind
the wall, a frontier that no amount of driving reveals.) Working on coarse cells keeps a full
detection at about a millisecond on the paper's maps.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .params import FrontierParams


def block_sum(mask: np.ndarray, cell: int) -> np.ndarray:
    """Sum of ``mask`` (bool or int) over ``cell`` x ``cell`` blocks, zero-padded: (Hc, Wc) float32."""
    h, w = mask.shape
    hc, wc = -(-h // cell), -(-w // cell)
    src: np.ndarray = mask.astype(np.float32)
    if (hc * cell, wc * cell) != (h, w):
        src = cv2.copyMakeBorder(src, 0, hc * cell - h, 0, wc * cell - w, cv2.BORDER_CONSTANT, value=0.0)
    # INTER_AREA with an integer factor is the exact block mean (and ~10x faster than a numpy reshape-sum).
    out: np.ndarray = cv2.resize(src, (wc, hc), interpolation=cv2.INTER_AREA) * float(cell * cell)
    return out


def _disk(radius_cells: int) -> np.ndarray:
    r = max(int(radius_cells), 0)
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))


@dataclass(frozen=True)
class CoarseMaps:
    """Coarse statistics of the agent's maps for one decision."""

    unknown: np.ndarray  # (Hc, Wc) unexplored free pixels per cell
    known: np.ndarray  # (Hc, Wc) explored free pixels per cell
    visits: np.ndarray  # (Hc, Wc) mean visit count per cell
    gain: np.ndarray  # (Hc, Wc) unexplored free pixels in the gain window around each cell
    interface: np.ndarray  # (Hc, Wc) explored free pixels with an unexplored free 4-neighbour


def coarse_maps(
    free: np.ndarray, known: np.ndarray, visits: np.ndarray, cell: int, gain_radius_px: float
) -> CoarseMaps:
    unknown_px = free & ~known
    unknown = block_sum(unknown_px, cell)
    # Slivers of 1-2 px along walls that the FoV grazes are no frontier: no pose reveals them.
    solid = cv2.morphologyEx(unknown_px.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    known_c = block_sum(known, cell)
    visits_c = block_sum(visits, cell) / float(cell * cell)
    k = 2 * round(gain_radius_px / cell) + 1
    gain = cv2.boxFilter(unknown, -1, (k, k), normalize=False, borderType=cv2.BORDER_CONSTANT)
    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    touching = cv2.dilate(solid, cross) > 0
    interface = block_sum(touching & known & free, cell)
    return CoarseMaps(unknown, known_c, visits_c, gain, interface)


def detect_frontiers(
    maps: CoarseMaps, reachable: np.ndarray, cell: int, detect_radius_px: float, interface: bool = True
) -> np.ndarray:
    """(Hc, Wc) bool: reachable, partly explored cells near the explored/unexplored interface (or,
    with ``interface=False``, the legacy test: near any unexplored free pixel)."""
    source = maps.interface if interface else maps.unknown
    near = cv2.dilate((source > 0).astype(np.uint8), _disk(int(np.ceil(detect_radius_px / cell)))) > 0
    return reachable & near & (maps.known > 0)


@dataclass(frozen=True)
class Candidate:
    """One scored goal candidate (fine px)."""

    xy: np.ndarray
    score: float
    gain_px: float
    cluster_cells: int
    look: np.ndarray | None = None  # the interface point to face on arrival (fine px)


def _penalty(xs: np.ndarray, ys: np.ndarray, points: list[np.ndarray], radius: float) -> np.ndarray:
    pen = np.zeros(xs.shape, dtype=np.float64)
    for p in points:
        pen += ((xs - p[0]) ** 2 + (ys - p[1]) ** 2) < radius * radius
    return pen


def cell_scores(
    maps: CoarseMaps,
    cx: np.ndarray,
    cy: np.ndarray,
    xy_agent: np.ndarray,
    cell: int,
    params: FrontierParams,
    tabu: list[np.ndarray],
    lengths: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scores S = w_dist*d/100 + w_visit*log(1+v) - w_gain*gain_fraction + w_tabu*[near tabu] of cells.

    ``d`` is the path length from ``lengths`` (Hc, Wc) when given, else the straight-line distance.
    Returns (score, fine x, fine y) arrays.
    """
    fx = (cx + 0.5) * cell - 0.5
    fy = (cy + 0.5) * cell - 0.5
    d = lengths[cy, cx] if lengths is not None else np.hypot(fx - xy_agent[0], fy - xy_agent[1])
    k = 2 * round(params.gain_radius_px / cell) + 1
    gain_frac = maps.gain[cy, cx] / float(k * k * cell * cell)
    visits = maps.visits[cy, cx]
    score = (
        params.w_dist * d / 100.0
        + params.w_visit * np.log1p(visits)
        - params.w_gain * gain_frac
        + params.w_tabu * _penalty(fx, fy, tabu, params.tabu_radius_px)
    )
    return score, fx, fy


def frontier_candidates(
    maps: CoarseMaps,
    frontier: np.ndarray,
    xy_agent: np.ndarray,
    cell: int,
    params: FrontierParams,
    tabu: list[np.ndarray],
    lengths: np.ndarray | None = None,
) -> list[Candidate]:
    """Cluster frontier cells (8-connected) and return each cluster's best cell, best first."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(frontier.astype(np.uint8), connectivity=8)
    if n <= 1:
        return []
    cy, cx = np.nonzero(frontier)
    lab = labels[cy, cx].astype(np.intp)  # cv2 types labels as int or float; they are int32
    sizes = stats[:, cv2.CC_STAT_AREA]
    keep = (sizes[lab] >= params.min_cluster_cells) & (maps.gain[cy, cx] >= params.min_gain_px)
    if not keep.any():
        return []
    cx, cy, lab = cx[keep], cy[keep], lab[keep]
    score, fx, fy = cell_scores(maps, cx, cy, xy_agent, cell, params, tabu, lengths)
    if params.interface:
        # The cluster's goal is its cell nearest the interface: driving there turns the FoV (which
        # follows the motion) onto the unexplored side, e.g. through a door beside a corridor's end.
        # Goals that failed or revealed nothing (tabu) come last, or one unrevealable corner would hold
        # the whole cluster's goal.
        to_interface = cv2.distanceTransform((maps.interface <= 0).astype(np.uint8), cv2.DIST_L2, 3)
        tabu_hits = _penalty(fx, fy, tabu, params.tabu_radius_px)
        key = to_interface[cy, cx] + 1e3 * tabu_hits
        best = _first_per_cluster(lab, key, score)
        # A cluster whose best goal already failed or revealed nothing ``max_tabu`` times is exhausted
        # for now (the tabu list is short, so it comes back later, approached from elsewhere).
        best = best[tabu_hits[best] < params.max_tabu]
        if best.size == 0:
            return []
        iy, ix = np.nonzero(maps.interface > 0)
        near = np.argmin((ix[None, :] - cx[best, None]) ** 2 + (iy[None, :] - cy[best, None]) ** 2, axis=1)
        looks = np.stack([(ix[near] + 0.5) * cell - 0.5, (iy[near] + 0.5) * cell - 0.5], axis=1)
    else:
        best = _first_per_cluster(lab, score)
        looks = None
    out = [
        Candidate(
            np.array([fx[i], fy[i]]),
            float(score[i]),
            float(maps.gain[cy[i], cx[i]]),
            int(sizes[lab[i]]),
            None if looks is None else looks[k],
        )
        for k, i in enumerate(best)
    ]
    out.sort(key=lambda c: c.score)
    return out


def _first_per_cluster(lab: np.ndarray, key: np.ndarray, tie: np.ndarray | None = None) -> np.ndarray:
    """Index of the smallest ``key`` (then ``tie``) of each cluster, in cluster-label order."""
    order = np.lexsort((key, lab) if tie is None else (tie, key, lab))
    first = np.ones(order.shape, dtype=bool)
    first[1:] = lab[order][1:] != lab[order][:-1]
    return order[first]


def revisit_candidates(
    maps: CoarseMaps,
    reachable_coords: np.ndarray,
    xy_agent: np.ndarray,
    cell: int,
    params: FrontierParams,
    recent: list[np.ndarray],
    rng: np.random.Generator,
) -> list[Candidate]:
    """Low-penalty revisit goals once nothing is left to explore: rarely seen, not too close, not recent."""
    if reachable_coords.shape[0] == 0:
        return []
    idx = rng.choice(
        reachable_coords.shape[0], size=min(params.revisit_samples, reachable_coords.shape[0]), replace=False
    )
    cx, cy = reachable_coords[idx, 0], reachable_coords[idx, 1]
    fx = (cx + 0.5) * cell - 0.5
    fy = (cy + 0.5) * cell - 0.5
    d = np.hypot(fx - xy_agent[0], fy - xy_agent[1])
    far = d >= params.revisit_min_px
    if far.any():
        cx, cy, fx, fy, d = cx[far], cy[far], fx[far], fy[far], d[far]
    score = (
        params.w_revisit_dist * d / 100.0
        + params.w_revisit_visit * np.log1p(maps.visits[cy, cx])
        + params.w_tabu * _penalty(fx, fy, recent, params.tabu_radius_px * 2.0)
    )
    order = np.argsort(score, kind="stable")
    return [Candidate(np.array([fx[i], fy[i]]), float(score[i]), 0.0, 0) for i in order[:8]]
