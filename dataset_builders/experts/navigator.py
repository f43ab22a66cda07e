"""Goal -> path -> action: planning on the eroded grid, replanning triggers and fallbacks.

Replans only when needed (no path, the goal moved, the agent left its path, the path is finished),
uses a straight segment when it is valid (no search), simplifies paths by greedy shortcutting that
never takes a path closer to the walls than the safety margin or the passage it came through, and
falls back instead of failing: off-map or invalid goals go to the nearest reachable cell, starts
outside the planning grid go to the nearest valid cell (or up the clearance gradient), and with the
legacy fixed margins narrow places use the relaxed levels. Fallbacks are counted per kind
(``fallback_counts``) and logged at DEBUG; the callers report the counts.
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass

import numpy as np

from .grid import PlanningGrid
from .grid_planner import GridPathPlanner
from .params import ExpertParams
from .path_follower import PathFollower
from .rrt_star import RrtStarPlanner

logger = logging.getLogger(__name__)


@dataclass
class NavStatus:
    """What the navigator did this step."""

    arrived: bool = False
    failed: bool = False
    replanned: bool = False


_SHORTCUT_WINDOW = 24  # vertices looked ahead per shortcut (bounds the work on long grid paths)


def shortcut(grid: PlanningGrid, level: int, path: np.ndarray) -> np.ndarray:
    """Greedy string pulling: from each kept vertex jump to the farthest vertex (within a window) in
    straight sight on the level. With the adaptive margin a jump must also keep the clearance the path
    had between its ends (up to footprint + safety margin), so shortcuts never hug a wall the path
    kept away from, even when they start in a narrow place."""
    n = path.shape[0]
    if n <= 2:
        return path
    target = grid.params.footprint_radius + grid.params.safety_margin
    adaptive = grid.params.adaptive_margin
    floor = np.minimum(grid.clearance_along(path), target) if adaptive else None
    out = [path[0]]
    i = 0
    while i < n - 1:
        j = min(n - 1, i + _SHORTCUT_WINDOW) if adaptive else n - 1
        while j > i + 1:
            if grid.segment_valid(level, path[i], path[j]) and (
                floor is None
                or j == i + 1
                or grid.segment_clear(path[i], path[j], float(floor[i + 1 : j].min()) - 1e-3)
            ):
                break
            j -= 1
        out.append(path[j])
        i = j
    return np.asarray(out)


class Navigator:
    """Owns the current path; one RRT* planner per erosion level, built lazily."""

    def __init__(self, grid: PlanningGrid, params: ExpertParams, momentum: float) -> None:
        self.grid = grid
        self.params = params
        self.follower = PathFollower(grid, params.follower, momentum)
        self._planners: dict[int, GridPathPlanner | RrtStarPlanner] = {}
        self._rng: np.random.Generator = np.random.default_rng(0)
        self.path_goal: np.ndarray | None = None
        self.requested_goal: np.ndarray | None = None
        self.level = 0
        self.fallback_counts: Counter[str] = Counter()
        self.n_replans = 0
        self.n_straight = 0
        self.n_fallbacks = 0
        self._calls = 0
        self._failed: tuple[np.ndarray, int] | None = None
        self._still = 0
        self._last_pos: np.ndarray | None = None

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self.path_goal = None
        self.requested_goal = None
        self.follower.path = None
        self.fallback_counts = Counter()
        self.n_replans = self.n_straight = self.n_fallbacks = 0
        self._calls = 0
        self._failed = None
        self._still = 0
        self._last_pos = None

    def planner(self, level: int) -> GridPathPlanner | RrtStarPlanner:
        if level not in self._planners:
            lv = self.grid.levels[level]
            if self.params.grid.planner == "grid":
                self._planners[level] = GridPathPlanner(lv.valid, lv.cost, self.grid.cell)
            else:
                self._planners[level] = RrtStarPlanner(lv.valid, lv.flat, self.params.rrt, self.grid.cell)
        return self._planners[level]

    def path_lengths(self, pos: np.ndarray, limit: float = np.inf) -> np.ndarray | None:
        """(Hc, Wc) cost-weighted path lengths [px] on level 0 from the agent's cell (or the nearest
        valid one) up to ``limit``, inf where unreachable or farther; None with the RRT* planner or
        off the grid."""
        if self.params.grid.planner != "grid":
            return None
        g = self.grid
        start = np.asarray(pos, dtype=np.float64)
        if not g.is_valid(0, start):
            near = g.nearest_valid(0, start)
            if near is None:
                return None
            start = near[0]
        planner = self.planner(0)
        assert isinstance(planner, GridPathPlanner)
        return planner.distances(g.to_coarse(start), limit)

    @property
    def rrt_query_ms(self) -> list[float]:
        return [ms for p in self._planners.values() for ms in p.stats.query_ms]

    @property
    def rrt_query_cpu_ms(self) -> list[float]:
        return [ms for p in self._planners.values() for ms in p.stats.query_cpu_ms]

    def warn(self, kind: str, message: str, *args: object) -> None:
        """Count a fallback of ``kind`` and log it at DEBUG (a normal event on narrow plans)."""
        self.n_fallbacks += 1
        self.fallback_counts[kind] += 1
        logger.debug("expert fallback (%s): " + message, kind, *args)

    def clear(self) -> None:
        self.follower.path = None
        self.path_goal = None
        self.requested_goal = None

    # ---- start / goal resolution ------------------------------------------------------------
    def _start(self, pos: np.ndarray) -> tuple[int, np.ndarray] | None:
        """(level, start point) of the most conservative level that holds or nearly holds the agent."""
        g = self.grid
        snap = g.params.snap_radius
        safe = self.params.follower.safe_clearance
        here = g.clearance_at(pos)
        if here <= 0.0:
            return None  # inside an obstacle: no plan can start here
        for level in range(len(g.levels)):
            if g.is_valid(level, pos):
                return level, pos
            near = g.nearest_valid(level, pos)
            if near is not None and near[1] <= snap and g.segment_clear(pos, near[0], min(safe, here)):
                return level, near[0]
        return None

    def _goal(self, level: int, start: np.ndarray, goal: np.ndarray) -> tuple[int, np.ndarray]:
        """Level and reachable goal point: the goal itself, or the nearest reachable cell."""
        g = self.grid
        snap = g.params.snap_radius
        # Relaxed levels are supersets of stricter ones, so ``start`` is valid on every level >= level.
        for lv in range(level, len(g.levels)):
            comp = g.component(lv, start)
            if g.component(lv, goal) == comp:
                return lv, goal
            near = g.nearest_valid(lv, goal, comp)
            if near is not None and near[1] <= snap:
                if lv == level and near[1] > g.cell * 1.5:
                    self.warn(
                        "goal-snapped",
                        "goal (%.0f, %.0f) not plannable; using (%.0f, %.0f)",
                        goal[0],
                        goal[1],
                        near[0][0],
                        near[0][1],
                    )
                return lv, near[0]
        comp = g.component(level, start)
        near = g.nearest_valid(level, goal, comp) if comp else None
        if near is None:
            return level, start
        self.warn(
            "unreachable-goal",
            "goal (%.0f, %.0f) unreachable; heading to nearest reachable (%.0f, %.0f)",
            goal[0],
            goal[1],
            near[0][0],
            near[0][1],
        )
        return level, near[0]

    # ---- main entry --------------------------------------------------------------------------
    def step(self, pos: np.ndarray, velocity: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, NavStatus]:
        """Action toward ``goal`` (fine px) from ``pos``; replans when needed."""
        g = self.grid
        status = NavStatus()
        pos = np.asarray(pos, dtype=np.float64)
        goal = np.asarray(goal, dtype=np.float64)
        if not g.in_map(goal):
            self.warn("goal-off-map", "goal %s outside the map; clipped", np.round(goal, 1).tolist())
            goal = g.clip_to_map(goal)
        if not g.in_map(pos):
            self.warn(
                "start-off-map", "agent position %s outside the map; braking", np.round(pos, 1).tolist()
            )
            return self.follower.safe(g.clip_to_map(pos), velocity, np.zeros(2)), status
        self._calls += 1
        if self._need_replan(pos, goal):
            if self._recently_failed(goal):
                # Do not re-run a failed RRT* query every step; the caller picks another goal meanwhile.
                status.failed = True
                return self.follower.escape(pos, velocity), status
            status.replanned = True
            if not self._replan(pos, goal):
                self._failed = (goal.copy(), self._calls)
                status.failed = True
                return self.follower.escape(pos, velocity), status
        action, finished = self.follower.act(pos, velocity)
        if finished:
            status.arrived = True
            self.follower.path = None
            self._still = 0
            return action, status
        self._still = (
            self._still + 1 if self._last_pos is not None and np.array_equal(pos, self._last_pos) else 0
        )
        self._last_pos = pos.copy()
        if self._still >= self.params.navigator.stall_steps:
            # The follower cannot make progress on this path (every step refused): give the goal up.
            self.warn("stalled", "no progress toward (%.0f, %.0f); goal given up", goal[0], goal[1])
            self._failed = (goal.copy(), self._calls)
            self.clear()
            self._still = 0
            status.failed = True
            return self.follower.escape(pos, velocity), status
        return action, status

    def _recently_failed(self, goal: np.ndarray) -> bool:
        if self._failed is None:
            return False
        g, at = self._failed
        near = float(np.hypot(*(goal - g))) <= self.params.navigator.goal_moved_px
        return near and self._calls - at <= self.params.navigator.failed_goal_cooldown

    def _need_replan(self, pos: np.ndarray, goal: np.ndarray) -> bool:
        np_ = self.params.navigator
        if self.follower.path is None or self.requested_goal is None:
            return True
        if float(np.hypot(*(goal - self.requested_goal))) > np_.goal_moved_px:
            return True
        return self.follower.distance_to_path > np_.off_path_px

    def _replan(self, pos: np.ndarray, goal: np.ndarray) -> bool:
        g = self.grid
        self.requested_goal = goal.copy()
        start_info = self._start(pos)
        if start_info is None:
            self.warn(
                "start-invalid",
                "agent at (%.0f, %.0f) in an obstacle or far from any planning cell; escaping",
                pos[0],
                pos[1],
            )
            self.follower.path = None
            return False
        level, start = start_info
        if level > 0 or not np.array_equal(start, pos):
            self.warn(
                "start-relaxed",
                "agent at (%.0f, %.0f) outside the planning grid; level %d",
                pos[0],
                pos[1],
                level,
            )
        level, target = self._goal(level, start, goal)
        if level > 0:
            # A relaxed level may only be needed locally: note it for the statistics.
            self.warn("relaxed-margin", "using relaxed safety margin %.1f px", g.levels[level].margin)
        self.level = level
        self.path_goal = target
        head = [pos] if not np.array_equal(start, pos) else []
        if g.segment_valid(level, start, target) and self._keeps_margin(start, target):
            self.n_straight += 1
            self.follower.set_path(np.asarray([*head, start, target]))
            return True
        self.n_replans += 1
        seed = int(self._rng.integers(0, 2**31 - 2))
        coarse = self.planner(level).plan(g.to_coarse(start), g.to_coarse(target), seed)
        if coarse is None:
            self.warn("plan-failed", "no path found to (%.0f, %.0f)", target[0], target[1])
            self.follower.path = None
            return False
        fine = g.to_fine(coarse)
        fine[0] = start
        if fine.shape[0] >= 2 and g.segment_valid(level, fine[-2], target):
            fine[-1] = target
        self.follower.set_path(np.asarray([*head, *shortcut(g, level, fine)]))
        return True

    def _keeps_margin(self, a: np.ndarray, b: np.ndarray) -> bool:
        """With the adaptive margin, a straight segment must keep footprint + margin, or the clearance
        of its two ends where they are narrower."""
        g = self.grid
        if not g.params.adaptive_margin:
            return True
        target = g.params.footprint_radius + g.params.safety_margin
        floor = min(target, g.clearance_at(a), g.clearance_at(b))
        return g.segment_clear(a, b, floor - 1e-3)
