"""Frontier-based exploration goal selection (used by all three experts when exploring).

Commits to a goal and re-evaluates it every ``reselect_every`` steps, when it is reached, when its
frontier is explored, or when planning to it failed; a new goal must beat the committed one by
``switch_margin``. Distances are path lengths from the agent when the planner provides them (one
search per selection), so a frontier behind a wall of a maze is not taken for a near one. With no
frontier left in the agent's region it picks low-penalty revisits (rarely seen places, not too close,
not recently chosen), so the agent never stalls.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

from .expert_view import ExpertView
from .frontiers import (
    Candidate,
    CoarseMaps,
    cell_scores,
    coarse_maps,
    detect_frontiers,
    frontier_candidates,
    revisit_candidates,
)
from .grid import PlanningGrid
from .navigator import NavStatus
from .params import FrontierParams


class FrontierExplorer:
    """Stateful goal selector; ``goal(view)`` returns the exploration goal for this step."""

    def __init__(
        self,
        grid: PlanningGrid,
        params: FrontierParams,
        path_lengths: Callable[[np.ndarray, float], np.ndarray | None] | None = None,
    ) -> None:
        self.grid = grid
        self.params = params
        self._path_lengths = path_lengths
        self.free = grid.free
        self._rng = np.random.default_rng(0)
        self.reset(self._rng)

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self.goal_xy: np.ndarray | None = None
        self.goal_kind = "none"
        self._since_select = 0
        self._force = True
        self._arrived_at_frontier = False
        self.look_xy: np.ndarray | None = None
        self._look_left = 0
        self.look_steps = self.params.look_steps
        self.recent: deque[np.ndarray] = deque(maxlen=self.params.recent_goals)
        self.tabu: deque[np.ndarray] = deque(maxlen=self.params.recent_goals)
        self.n_selections = 0
        self.fully_explored_step = -1
        self._lengths: np.ndarray | None = None

    def notify(self, status: NavStatus) -> None:
        if status.failed and self.goal_xy is not None:
            self.tabu.append(self.goal_xy.copy())
            self._force = True
        if status.arrived:
            self._force = True
            self._arrived_at_frontier = self.goal_kind == "frontier"

    def invalidate(self) -> None:
        """Force a reselection at the next call (e.g. after a tracking phase)."""
        self._force = True

    def _reachable(self, xy: np.ndarray) -> tuple[np.ndarray, int]:
        g = self.grid
        comp = g.component(0, xy)
        if comp == 0:
            near = g.nearest_valid(0, xy)
            comp = g.component(0, near[0]) if near is not None else 0
        if comp == 0:
            return np.zeros_like(g.levels[0].valid), 0
        return g.levels[0].labels == comp, comp

    def look_target(self, view: ExpertView) -> np.ndarray | None:
        """The interface point to turn the FoV onto, for ``look_steps`` steps after reaching a frontier
        goal (the heading follows the motion, so reaching a goal does not mean having looked)."""
        p = self.params
        if self._look_left <= 0 and self.goal_xy is not None and self.goal_kind == "frontier":
            if self.look_xy is not None and float(np.hypot(*(self.goal_xy - view.xy))) <= p.goal_reached_px:
                self._look_left = self.look_steps
        if self._look_left <= 0 or self.look_xy is None:
            return None
        self._look_left -= 1
        target = self.look_xy
        if self._look_left == 0:
            self.look_xy = None  # looked: the goal counts as reached at the next call
        return target

    def goal(self, view: ExpertView) -> np.ndarray:
        p = self.params
        xy = view.xy
        self._since_select += 1
        if self.goal_xy is not None and float(np.hypot(*(self.goal_xy - xy))) <= p.goal_reached_px:
            self._force = True
            self._arrived_at_frontier = self.goal_kind == "frontier"
        if self.goal_xy is not None and not self._force and self._since_select < p.reselect_every:
            return self.goal_xy
        self._select(view)
        return self.goal_xy if self.goal_xy is not None else xy

    def _select(self, view: ExpertView) -> None:
        p = self.params
        g = self.grid
        xy = view.xy
        maps = coarse_maps(
            self.free, np.asarray(view.known), np.asarray(view.visits), g.cell, p.gain_radius_px
        )
        reachable, comp = self._reachable(xy)
        if self._arrived_at_frontier and self.goal_xy is not None:
            # Reached but its unknown space is still there (occluded pocket): do not come back soon.
            cx, cy = g.cell_of(self.goal_xy)
            if (
                0 <= cy < maps.gain.shape[0]
                and 0 <= cx < maps.gain.shape[1]
                and maps.gain[cy, cx] >= p.min_gain_px
            ):
                self.tabu.append(self.goal_xy.copy())
        self._arrived_at_frontier = False
        frontier = detect_frontiers(maps, reachable, g.cell, p.detect_radius_px, p.interface)
        cands = self._frontier_candidates(maps, frontier, xy, p.search_px)
        if not cands and self._lengths is not None:
            cands = self._frontier_candidates(maps, frontier, xy, np.inf)
        kind = "frontier"
        if not cands:
            if self.fully_explored_step < 0:
                self.fully_explored_step = view.step
            kind = "revisit"
            if self.goal_kind == "revisit" and not self._force and self.goal_xy is not None:
                self._since_select = 0
                return
            cands = revisit_candidates(
                maps,
                g.levels[0].coords(comp) if comp else np.zeros((0, 2), np.int64),
                xy,
                g.cell,
                p,
                list(self.recent),
                self._rng,
            )
        if not cands:
            self.goal_xy, self.goal_kind = None, "none"
            return
        best = cands[0]
        if not self._force and self.goal_xy is not None and self.goal_kind == kind == "frontier":
            cur = self._current_score(maps, xy)
            if cur is not None and best.score > cur - p.switch_margin:
                self._since_select = 0
                return
        self.goal_xy, self.goal_kind = best.xy, kind
        self.look_xy = best.look
        self._look_left = 0
        self.recent.append(best.xy.copy())
        self.n_selections += 1
        self._since_select = 0
        self._force = False

    def _frontier_candidates(
        self, maps: CoarseMaps, frontier: np.ndarray, xy: np.ndarray, limit: float
    ) -> list[Candidate]:
        """Scored clusters; with path lengths, only frontiers within ``limit`` px of path count."""
        g = self.grid
        self._lengths = self._path_lengths(xy, limit) if self._path_lengths is not None else None
        if self._lengths is not None:
            frontier = frontier & np.isfinite(self._lengths)
        return frontier_candidates(maps, frontier, xy, g.cell, self.params, list(self.tabu), self._lengths)

    def _current_score(self, maps: CoarseMaps, xy: np.ndarray) -> float | None:
        assert self.goal_xy is not None
        g = self.grid
        cx, cy = g.cell_of(self.goal_xy)
        if not (0 <= cx < maps.gain.shape[1] and 0 <= cy < maps.gain.shape[0]):
            return None
        if maps.gain[cy, cx] < self.params.min_gain_px:
            return None  # its frontier was explored: any candidate is better
        lengths = self._lengths
        if lengths is not None and not np.isfinite(lengths[cy, cx]):
            return None
        s, _, _ = cell_scores(
            maps, np.array([cx]), np.array([cy]), xy, g.cell, self.params, list(self.tabu), lengths
        )
        return float(s[0])
