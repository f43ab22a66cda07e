"""Occupancy map, 5x5 chamfer distance transform and the largest connected free region (pure numpy)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

# OpenCV's DIST_L2 / 5x5 chamfer coefficients; OpenCV works in float32, and so do we, so thresholds
# like dist >= 8 select exactly the cells the reference code selects.
_A = np.float32(1.0)
_B = np.float32(1.4)
_C = np.float32(2.1969)
_BIG = np.float32(1e20)
MAX_MAP_SIDE_PX = 8192


def footprint_clearance(footprint_px: int) -> float:
    """Obstacle distance a cell needs for a square footprint of side ``footprint_px`` centred on it to be
    free at any heading: the half-diagonal plus one cell of corner rounding (4.54 px for 5 px)."""
    return footprint_px * float(np.sqrt(2.0)) / 2.0 + 1.0


def _row_pass(cand: np.ndarray, ramp: np.ndarray) -> np.ndarray:
    """Solve ``e[x] = min(cand[x], e[x-1] + 1)`` for a whole row: a running minimum of ``cand - x``.

    Done in float64, where ``cand + k`` is exact, and rounded to float32 once.
    """
    return (np.minimum.accumulate(cand.astype(np.float64) - ramp) + ramp).astype(np.float32)


def chamfer_distance(free: np.ndarray) -> np.ndarray:
    """5x5 chamfer distance (a=1, b=1.4, c=2.1969) of every cell to the nearest obstacle.

    Two raster passes like OpenCV ``distanceTransform(DIST_L2, 5)``: each row takes the 7 mask
    neighbours in the finished rows at once, and the in-row recurrence ``d[x] = min(d[x], d[x-1] + a)``
    is solved for the whole row as a running minimum. The image border is not an obstacle.
    Returns float32 (H, W).
    """
    free = np.asarray(free, dtype=bool)
    h, w = free.shape
    t = np.full((h + 4, w + 4), _BIG, dtype=np.float32)
    ramp = np.arange(w, dtype=np.float64)
    obstacle = ~free
    for y in range(h):
        r = y + 2
        up1, up2 = t[r - 1], t[r - 2]
        cand = np.minimum(up2[1 : w + 1], up2[3 : w + 3]) + _C
        np.minimum(cand, np.minimum(up1[0:w], up1[4 : w + 4]) + _C, out=cand)
        np.minimum(cand, np.minimum(up1[1 : w + 1], up1[3 : w + 3]) + _B, out=cand)
        np.minimum(cand, up1[2 : w + 2] + _A, out=cand)
        cand[obstacle[y]] = 0
        t[r, 2 : w + 2] = _row_pass(cand, ramp)
    for y in range(h - 1, -1, -1):
        r = y + 2
        dn1, dn2 = t[r + 1], t[r + 2]
        cand = np.minimum(dn2[1 : w + 1], dn2[3 : w + 3]) + _C
        np.minimum(cand, np.minimum(dn1[0:w], dn1[4 : w + 4]) + _C, out=cand)
        np.minimum(cand, np.minimum(dn1[1 : w + 1], dn1[3 : w + 3]) + _B, out=cand)
        np.minimum(cand, dn1[2 : w + 2] + _A, out=cand)
        np.minimum(cand, t[r, 2 : w + 2], out=cand)
        t[r, 2 : w + 2] = _row_pass(cand[::-1], ramp)[::-1]
    return t[2 : h + 2, 2 : w + 2].copy()


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Horizontal runs of True cells: (row, start, end) with end exclusive, in row-major order."""
    h, w = mask.shape
    padded = np.zeros((h, w + 2), dtype=np.int8)
    padded[:, 1:-1] = mask
    d = np.diff(padded, axis=1)
    rs, starts = np.nonzero(d == 1)
    _, ends = np.nonzero(d == -1)
    return rs, starts, ends


def largest_component(mask: np.ndarray) -> np.ndarray:
    """The largest 4-connected component of ``mask`` (ties: the one whose first run comes first)."""
    mask = np.asarray(mask, dtype=bool)
    rows, starts, ends = _runs(mask)
    n = rows.size
    if n == 0:
        return np.zeros_like(mask)
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    row_first = np.searchsorted(rows, np.arange(mask.shape[0] + 1))
    sl, el = starts.tolist(), ends.tolist()
    for y in range(mask.shape[0] - 1):
        i, i_end = int(row_first[y]), int(row_first[y + 1])
        j, j_end = i_end, int(row_first[y + 2])
        while i < i_end and j < j_end:
            if sl[i] < el[j] and sl[j] < el[i]:
                a, b = find(i), find(j)
                if a != b:
                    parent[max(a, b)] = min(a, b)
            if el[i] < el[j]:
                i += 1
            else:
                j += 1
    roots = np.fromiter((find(i) for i in range(n)), dtype=np.int64, count=n)
    sizes = np.bincount(roots, weights=(ends - starts).astype(np.float64), minlength=n)
    best = int(np.argmax(sizes))
    sel = roots == best
    h, w = mask.shape
    toggles = np.zeros((h, w + 1), dtype=np.int32)
    np.add.at(toggles, (rows[sel], starts[sel]), 1)
    np.add.at(toggles, (rows[sel], ends[sel]), -1)
    return np.cumsum(toggles, axis=1)[:, :w] > 0


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """A grid of free (True) and obstacle (False) cells, one cell per pixel, indexed ``free[y, x]``.

    ``dist`` is the 5x5 chamfer distance to the nearest obstacle (computed from ``free`` when omitted).
    """

    free: np.ndarray
    name: str = "map"
    dist: np.ndarray = field(default=None)  # type: ignore[arg-type]

    def __post_init__(self) -> None:
        free = np.asarray(self.free)
        if free.ndim != 2:
            raise ValueError(f"OccupancyMap.free must be 2-D, got shape {free.shape}")
        h, w = free.shape
        if min(h, w) < 8 or max(h, w) > MAX_MAP_SIDE_PX:
            raise ValueError(
                f"OccupancyMap.free must have sides in [8, {MAX_MAP_SIDE_PX}] px, got {free.shape}"
            )
        free = np.ascontiguousarray(free, dtype=bool)
        if not free.any():
            raise ValueError(f"OccupancyMap.free of map {self.name!r} has no free cell")
        free.setflags(write=False)
        object.__setattr__(self, "free", free)
        if self.dist is None:
            dist = chamfer_distance(free)
        else:
            dist = np.ascontiguousarray(self.dist, dtype=np.float32)
            if dist.shape != free.shape:
                raise ValueError(f"OccupancyMap.dist must have shape {free.shape}, got {dist.shape}")
        dist.setflags(write=False)
        object.__setattr__(self, "dist", dist)

    @property
    def height(self) -> int:
        return int(self.free.shape[0])

    @property
    def width(self) -> int:
        return int(self.free.shape[1])

    @cached_property
    def largest_component(self) -> np.ndarray:
        comp = largest_component(self.free)
        comp.setflags(write=False)
        return comp

    @cached_property
    def n_free(self) -> int:
        return int(np.count_nonzero(self.free))

    def padded_free(self, pad: int) -> np.ndarray:
        """``free`` with a border of ``pad`` obstacle cells (cached per pad; read-only)."""
        cache: dict[int, np.ndarray] = self.__dict__.setdefault("_padded", {})
        if pad not in cache:
            out = np.zeros((self.height + 2 * pad, self.width + 2 * pad), dtype=bool)
            out[pad : pad + self.height, pad : pad + self.width] = self.free
            out.setflags(write=False)
            cache[pad] = out
        return cache[pad]

    def traversable_region(self, footprint_px: int) -> np.ndarray:
        """The largest 4-connected region of cells where a ``footprint_px`` square footprint fits at any
        heading (``dist >= footprint_clearance``): the space an agent can travel, without the pockets
        it cannot leave and the rooms behind passages narrower than the footprint. Cached, read-only;
        all False if the footprint fits nowhere."""
        cache: dict[int, np.ndarray] = self.__dict__.setdefault("_traversable", {})
        if footprint_px not in cache:
            region = largest_component(self.dist >= footprint_clearance(footprint_px))
            region.setflags(write=False)
            cache[footprint_px] = region
        return cache[footprint_px]

    def spawn_mask(self, clearance: float, footprint_px: int | None = None) -> np.ndarray:
        """Cells with ``dist >= clearance`` inside the region a ``footprint_px`` agent can travel (the
        largest connected free region when ``footprint_px`` is None)."""
        region = self.largest_component if footprint_px is None else self.traversable_region(footprint_px)
        return (self.dist >= clearance) & region

    def __getstate__(self) -> dict[str, object]:
        # cached_property lives in __dict__; pickle only the defining arrays.
        return {"free": self.free, "name": self.name, "dist": self.dist}

    def __setstate__(self, state: dict[str, object]) -> None:
        for k, v in state.items():
            object.__setattr__(self, k, v)
