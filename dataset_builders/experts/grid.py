"""Planning grid: the known free space eroded by the footprint (+ a safety margin), on coarse cells.

With ``adaptive_margin`` (the default) there is one level, eroded by the footprint alone, and a
per-cell cost that grows as the clearance falls below footprint + safety margin: planned paths keep
the full margin where space allows and shrink it toward the footprint in narrow passages. The cell is
the coarsest of ``coarse_cell`` / ``cell`` that keeps the plan connected (4 px on roomy plans, 2 px on
tight ones). Without it (the legacy experts) several fixed erosion levels are kept (the full margin
first, then the relaxed ones) so that an agent in a gap narrower than the margin still gets a plan.
Coordinates: world pixels (x right, y down, pixel j centred at x = j). Coarse cell c covers pixels
[c * cell, (c + 1) * cell); the continuous coarse coordinate of x is u = (x + 0.5) / cell.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .params import GridParams


@dataclass
class GridLevel:
    """One erosion level: ``valid[cy, cx]`` (coarse), its 4-connected component labels and caches."""

    margin: float
    clearance: float
    valid: np.ndarray
    labels: np.ndarray
    flat: list[bool]
    cost: np.ndarray  # (Hc, Wc) float64 traversal cost per unit length (1 = full margin), inf if invalid
    _coords: dict[int, np.ndarray] = field(default_factory=dict)

    def coords(self, component: int) -> np.ndarray:
        """(M, 2) int coarse (cx, cy) of the cells of a component (0 = every valid cell); cached."""
        if component not in self._coords:
            mask = self.valid if component == 0 else self.labels == component
            ys, xs = np.nonzero(mask)
            self._coords[component] = np.stack([xs, ys], axis=1).astype(np.int64)
        return self._coords[component]


def _block_min(values: np.ndarray, cell: int) -> np.ndarray:
    """Minimum of ``values`` over ``cell`` x ``cell`` blocks, padded with 0 (outside the map)."""
    h, w = values.shape
    hc, wc = -(-h // cell), -(-w // cell)
    padded = np.zeros((hc * cell, wc * cell), dtype=values.dtype)
    padded[:h, :w] = values
    out: np.ndarray = padded.reshape(hc, cell, wc, cell).min(axis=(1, 3))
    return out


def _largest_label(valid: np.ndarray) -> np.ndarray:
    n, labels, stats, _ = cv2.connectedComponentsWithStats(valid.astype(np.uint8), connectivity=4)
    if n <= 1:
        return np.zeros_like(valid)
    return np.asarray(labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA])), dtype=bool)


def choose_cell(clearance_map: np.ndarray, params: GridParams) -> int:
    """The planning cell of a plan: ``coarse_cell`` on roomy plans, ``cell`` on tight ones.

    A plan is roomy when its footprint region stays connected at the full margin (every passage keeps
    it). A tight plan of at most ``fine_max_px`` free pixels gets the fine cell (paths through narrow
    passages need it to stay on their middle); a larger one keeps the coarse cell if that loses no
    passage: every pixel with clearance >= footprint + coarse_cell * sqrt 2 lies in a valid coarse
    cell, and if such pixels of the footprint's region fall outside the largest coarse region, a passage
    the footprint can use was lost at the coarse cell.
    """
    c, r = params.coarse_cell, params.footprint_radius
    if c == params.cell:
        return c
    fine = _largest_label(clearance_map >= r)
    wide = fine & (clearance_map >= r + params.safety_margin)
    n_wide = int(np.count_nonzero(wide))
    if n_wide and np.count_nonzero(wide & _largest_label(wide)) >= params.keep_fraction * n_wide:
        return c
    if int(np.count_nonzero(clearance_map > 0)) <= params.fine_max_px:
        return params.cell
    inner = fine & (clearance_map >= r + c * np.sqrt(2.0))
    n_inner = int(np.count_nonzero(inner))
    if n_inner == 0:
        return params.cell
    coarse = _largest_label(_block_min(clearance_map, c) >= r)
    up = np.repeat(np.repeat(coarse, c, axis=0), c, axis=1)[: inner.shape[0], : inner.shape[1]]
    kept = int(np.count_nonzero(inner & up)) / n_inner
    return c if kept >= params.keep_fraction else params.cell


class PlanningGrid:
    """Eroded, downsampled free space with components, snapping and segment checks."""

    def __init__(self, free: np.ndarray, dist: np.ndarray, params: GridParams) -> None:
        if free.ndim != 2 or free.shape != dist.shape:
            raise ValueError(f"free {free.shape} and dist {dist.shape} must be equal 2-D shapes")
        self.params = params
        self.free = np.ascontiguousarray(free, dtype=bool)
        self.dist = np.ascontiguousarray(dist, dtype=np.float32)
        self.height, self.width = free.shape
        h, w = free.shape
        # Distance to the map border, so that planned positions never leave the map.
        ys, xs = np.mgrid[0:h, 0:w]
        border = np.minimum(np.minimum(xs, w - 1 - xs), np.minimum(ys, h - 1 - ys)).astype(np.float32) + 1.0
        clearance_map = np.minimum(self.dist, border)
        self.cell = choose_cell(clearance_map, params)
        cell_clearance = _block_min(clearance_map, self.cell).astype(np.float64)
        r, m = params.footprint_radius, params.safety_margin
        margins = (0.0,) if params.adaptive_margin else (m, *params.relaxed_margins)
        self.levels: list[GridLevel] = []
        for margin in margins:
            clearance = r + margin
            valid = cell_clearance >= clearance
            _, labels = cv2.connectedComponents(valid.astype(np.uint8), connectivity=4)
            cost = np.full(valid.shape, np.inf)
            if params.adaptive_margin and m > 0:
                # Quadratic in the margin shortfall: 1 + w at the footprint, 1 from the full margin on.
                short = np.clip((r + m - cell_clearance) / m, 0.0, 1.0)
                cost[valid] = 1.0 + params.clearance_weight * short[valid] ** 2
            else:
                cost[valid] = 1.0
            self.levels.append(
                GridLevel(margin, clearance, valid, labels.astype(np.int32), valid.ravel().tolist(), cost)
            )

    # ---- coordinates -------------------------------------------------------------------------
    def to_coarse(self, xy: np.ndarray) -> np.ndarray:
        return (np.asarray(xy, dtype=np.float64) + 0.5) / self.cell

    def to_fine(self, uv: np.ndarray) -> np.ndarray:
        return np.asarray(uv, dtype=np.float64) * self.cell - 0.5

    def cell_of(self, xy: np.ndarray) -> tuple[int, int]:
        u = self.to_coarse(xy)
        return int(np.floor(u[0])), int(np.floor(u[1]))

    def cell_center(self, cx: int, cy: int) -> np.ndarray:
        return self.to_fine(np.array([cx + 0.5, cy + 0.5]))

    def in_map(self, xy: np.ndarray) -> bool:
        x, y = float(xy[0]), float(xy[1])
        return bool(
            np.isfinite(x)
            and np.isfinite(y)
            and -0.5 <= x < self.width - 0.5
            and -0.5 <= y < self.height - 0.5
        )

    def clip_to_map(self, xy: np.ndarray) -> np.ndarray:
        xy = np.nan_to_num(np.asarray(xy, dtype=np.float64), nan=0.0, posinf=1e9, neginf=-1e9)
        return np.array([np.clip(xy[0], 0.0, self.width - 1.0), np.clip(xy[1], 0.0, self.height - 1.0)])

    # ---- queries -----------------------------------------------------------------------------
    def is_valid(self, level: int, xy: np.ndarray) -> bool:
        lv = self.levels[level]
        cx, cy = self.cell_of(xy)
        if not (0 <= cx < lv.valid.shape[1] and 0 <= cy < lv.valid.shape[0]):
            return False
        return bool(lv.valid[cy, cx])

    def component(self, level: int, xy: np.ndarray) -> int:
        """Component label of the cell under ``xy`` (0 = not a valid cell)."""
        lv = self.levels[level]
        cx, cy = self.cell_of(xy)
        if not (0 <= cx < lv.valid.shape[1] and 0 <= cy < lv.valid.shape[0]):
            return 0
        return int(lv.labels[cy, cx])

    def nearest_valid(
        self, level: int, xy: np.ndarray, component: int = 0
    ) -> tuple[np.ndarray, float] | None:
        """Centre of the nearest valid cell (of ``component``; 0 = any) and its distance [px]."""
        coords = self.levels[level].coords(component)
        if coords.shape[0] == 0:
            return None
        u = self.to_coarse(xy) - 0.5
        d2 = (coords[:, 0] - u[0]) ** 2 + (coords[:, 1] - u[1]) ** 2
        i = int(np.argmin(d2))
        centre = self.cell_center(int(coords[i, 0]), int(coords[i, 1]))
        return centre, float(np.hypot(*(centre - np.asarray(xy, dtype=np.float64))))

    def segment_valid(self, level: int, a: np.ndarray, b: np.ndarray) -> bool:
        """Every point of segment a-b (fine px) lies in a valid cell (sampled at half a cell)."""
        ua, ub = self.to_coarse(a), self.to_coarse(b)
        n = int(np.ceil(2.0 * float(np.hypot(*(ub - ua))))) + 1
        t = np.linspace(0.0, 1.0, n)
        cx = np.floor(ua[0] + t * (ub[0] - ua[0])).astype(np.int64)
        cy = np.floor(ua[1] + t * (ub[1] - ua[1])).astype(np.int64)
        valid = self.levels[level].valid
        if cx.min() < 0 or cy.min() < 0 or cx.max() >= valid.shape[1] or cy.max() >= valid.shape[0]:
            return False
        return bool(valid[cy, cx].all())

    def segment_clear(self, a: np.ndarray, b: np.ndarray, clearance: float) -> bool:
        """Every pixel of segment a-b (fine, 0.5 px steps) has obstacle distance >= ``clearance``."""
        a = np.asarray(a, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        n = int(np.ceil(2.0 * float(np.hypot(*(b - a))))) + 1
        t = np.linspace(0.0, 1.0, n)
        x = np.rint(a[0] + t * (b[0] - a[0])).astype(np.int64)
        y = np.rint(a[1] + t * (b[1] - a[1])).astype(np.int64)
        if x.min() < 0 or y.min() < 0 or x.max() >= self.width or y.max() >= self.height:
            return False
        return bool((self.dist[y, x] >= clearance).all())

    def line_of_sight(self, a: np.ndarray, b: np.ndarray) -> bool:
        """No obstacle pixel on segment a-b (visibility through the known ground-truth map)."""
        return self.segment_clear(a, b, 0.5)

    def clearance_along(self, points: np.ndarray) -> np.ndarray:
        """(N,) obstacle distance [px] of the pixels under ``points`` (N, 2) (0 outside the map)."""
        pts = np.rint(np.asarray(points, dtype=np.float64)).astype(np.int64)
        x, y = pts[:, 0], pts[:, 1]
        inside = (x >= 0) & (y >= 0) & (x < self.width) & (y < self.height)
        out = np.zeros(pts.shape[0], dtype=np.float64)
        out[inside] = self.dist[y[inside], x[inside]]
        return out

    def clearance_at(self, xy: np.ndarray) -> float:
        """Obstacle distance [px] of the pixel under ``xy`` (0 outside the map)."""
        x, y = int(np.rint(xy[0])), int(np.rint(xy[1]))
        if not (0 <= x < self.width and 0 <= y < self.height):
            return 0.0
        return float(self.dist[y, x])
