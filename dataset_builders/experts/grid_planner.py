"""Shortest paths on the planning grid's cost field: Dijkstra (scipy) on the 8-connected valid cells.

We deliberately differ from the paper here: it plans with RRT*, which cannot get through lattice mazes
of one-cell corridors within a bounded iteration budget; a grid search is complete, deterministic and,
with the clearance cost, keeps the safety margin where there is room for it. RRT* stays available
(``GridParams.planner = "rrt"``). One search from the agent gives both the path to the goal and the
path lengths to every frontier (the explorer scores candidates by them), so it is cached per start
cell.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from .rrt_star import RrtStats

# (dy, dx) of the 4 forward neighbours; the reverse edges come from the symmetric search.
_STEPS = ((0, 1), (1, 0), (1, 1), (1, -1))
# Bounded searches: 4 x the straight line, at least 300 px of (cost-weighted) path.
_LIMIT_FACTOR = 4.0
_LIMIT_MIN_PX = 300.0


def _shift(a: np.ndarray, dy: int, dx: int) -> tuple[np.ndarray, np.ndarray]:
    """Views (a[y, x], a[y + dy, x + dx]) over every pair that lies inside the array."""
    h, w = a.shape
    x0, x1 = max(0, -dx), w - max(0, dx)
    return a[0 : h - dy, x0:x1], a[dy:h, x0 + dx : x1 + dx]


class GridPathPlanner:
    """Dijkstra on ``valid[cy, cx]`` with edge weight = length [px] x mean cost of its two cells.

    Diagonal moves need both side cells valid (no corner cutting). Paths are in continuous coarse
    coordinates (cell centres at c + 0.5), like ``RrtStarPlanner``'s.
    """

    def __init__(self, valid: np.ndarray, cost: np.ndarray, cell: int) -> None:
        self.valid = np.asarray(valid, dtype=bool)
        self.height, self.width = self.valid.shape
        self.cell = cell
        index = np.full(self.valid.shape, -1, dtype=np.int64)
        ys, xs = np.nonzero(self.valid)
        index[ys, xs] = np.arange(ys.size)
        self._index = index
        self._xy = np.stack([xs, ys], axis=1)
        rows, cols, weights = [], [], []
        for dy, dx in _STEPS:
            a, b = _shift(index, dy, dx)
            ca, cb = _shift(cost, dy, dx)
            ok = (a >= 0) & (b >= 0)
            if dy and dx:
                # The side cells (y, x + dx) and (y + dy, x) of a diagonal step must be valid too.
                side_a, _ = _shift(index[:, dx:] if dx > 0 else index[:, :dx], dy, 0)
                _, side_b = _shift(index[:, :-dx] if dx > 0 else index[:, -dx:], dy, 0)
                ok &= (side_a >= 0) & (side_b >= 0)
            length = cell * (math.sqrt(2.0) if dy and dx else 1.0)
            rows.append(a[ok])
            cols.append(b[ok])
            weights.append(length * 0.5 * (ca[ok] + cb[ok]))
        n = ys.size
        r, c, wt = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
        # Both directions stored once: a directed search then needs no conversion per query.
        self._graph = csr_matrix(
            (np.concatenate([wt, wt]), (np.concatenate([r, c]), np.concatenate([c, r]))), shape=(n, n)
        )
        self._tree_node = -1
        self._tree_limit = 0.0
        self._dist = np.zeros(0)
        self._pred = np.zeros(0, dtype=np.int32)
        self.stats = RrtStats()

    def limit_for(self, start: np.ndarray, goal: np.ndarray) -> float:
        """Search bound of a query: a few times the straight-line length [px]."""
        straight = float(np.hypot(*(np.asarray(goal) - np.asarray(start)))) * self.cell
        return max(_LIMIT_FACTOR * straight, _LIMIT_MIN_PX)

    def node(self, uv: np.ndarray) -> int:
        """Graph node of the cell under coarse coordinate ``uv`` (-1 if none)."""
        cx, cy = math.floor(uv[0]), math.floor(uv[1])
        if not (0 <= cx < self.width and 0 <= cy < self.height):
            return -1
        return int(self._index[cy, cx])

    def _tree(self, node: int, limit: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
        """Shortest-path tree from ``node`` up to cost ``limit`` (cached: a tree with a larger limit from
        the same node answers too)."""
        if node != self._tree_node or limit > self._tree_limit:
            c0 = time.thread_time()
            dist, pred = dijkstra(
                self._graph, directed=True, indices=node, return_predecessors=True, limit=limit
            )
            self._dist, self._pred, self._tree_node, self._tree_limit = dist, pred, node, limit
            self.stats.search_ms.append(1e3 * (time.thread_time() - c0))
        return self._dist, self._pred

    def distances(self, start_uv: np.ndarray, limit: float = math.inf) -> np.ndarray | None:
        """(Hc, Wc) cost-weighted path length [px] from the cell of ``start_uv`` up to ``limit`` (inf:
        unreachable or farther)."""
        node = self.node(start_uv)
        if node < 0:
            return None
        dist, _ = self._tree(node, limit)
        out = np.full(self.valid.shape, np.inf)
        out[self._xy[:, 1], self._xy[:, 0]] = dist
        return out

    def plan(self, start: np.ndarray, goal: np.ndarray, seed: int) -> np.ndarray | None:
        """Path (N, 2) in coarse coordinates from ``start`` to ``goal`` (both valid), or None.

        ``seed`` is unused (the search is deterministic); it keeps the planner interface of RRT*.
        """
        del seed
        t0, c0 = time.perf_counter(), time.thread_time()
        s, g = self.node(start), self.node(goal)
        path = None
        if s >= 0 and g >= 0:
            # A bounded search first (most goals are near), the whole grid only when it falls short.
            dist, pred = self._tree(s, self.limit_for(start, goal))
            if not np.isfinite(dist[g]):
                dist, pred = self._tree(s)
            if np.isfinite(dist[g]):
                nodes = [g]
                while nodes[-1] != s:
                    nodes.append(int(pred[nodes[-1]]))
                cells = self._xy[np.asarray(nodes[::-1])].astype(np.float64) + 0.5
                cells[0], cells[-1] = start, goal
                path = cells
        self.stats.record(t0, c0, path is not None)
        return path
