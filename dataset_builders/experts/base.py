"""Common expert machinery: per-map planning grid, navigator, explorer, timing and mode statistics."""

from __future__ import annotations

import hashlib
import math
import time
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from .expert_view import ExpertView
from .explorer import FrontierExplorer
from .grid import PlanningGrid
from .navigator import Navigator, NavStatus
from .params import ExpertParams
from .tracking import Tracker

EXPLORE = "explore"
TRACK = "track"


def _momentum(world_params: Any) -> float:
    agent = getattr(world_params, "agent", None)
    for name in ("momentum", "simple_momentum"):
        if agent is not None and hasattr(agent, name):
            return float(getattr(agent, name))
    return 0.5


class Expert(ABC):
    """Base class. ``reset(occupancy, world_params, rng)`` once per episode, then ``act(view)`` per step.

    ``occupancy`` is the env's ``OccupancyMap`` (``free``, ``dist``); ``world_params`` its
    ``WorldParams`` (only the agent's momentum is read); ``rng`` the episode's Generator, the single
    source of randomness (OMPL is reseeded from it per query).
    """

    name: ClassVar[str] = ""
    task: ClassVar[str] = ""

    def __init__(self, params: ExpertParams | None = None) -> None:
        self.params = params if params is not None else ExpertParams()
        self._grid_key: tuple[Any, ...] | None = None
        self.grid: PlanningGrid | None = None
        self.nav: Navigator | None = None
        self.explorer: FrontierExplorer | None = None
        self.tracker: Tracker | None = None
        self.mode = EXPLORE
        self.decision_s = 0.0
        self.decision_cpu_s = 0.0  # CPU time of this thread: robust to a loaded machine
        self.n_decisions = 0
        self.mode_counts: dict[str, int] = {EXPLORE: 0, TRACK: 0}
        self._rng = np.random.default_rng(0)
        self._max_step_px = 10.0
        self._momentum = 0.0
        self._goal_xy: np.ndarray | None = None
        self._goal_kind = "none"

    def reset(self, occupancy: Any, world_params: Any, rng: np.random.Generator) -> None:
        free = np.asarray(occupancy.free, dtype=bool)
        dist = np.asarray(occupancy.dist, dtype=np.float32)
        momentum = _momentum(world_params)
        key = (free.shape, hashlib.sha1(np.packbits(free).tobytes()).hexdigest(), momentum)
        if key != self._grid_key or self.grid is None:
            # The grid (and its lazily built OMPL planners) is reused across episodes on one map.
            self.grid = PlanningGrid(free, dist, self.params.grid)
            self.nav = Navigator(self.grid, self.params, momentum)
            self.explorer = FrontierExplorer(self.grid, self.params.frontier, self.nav.path_lengths)
            self.tracker = Tracker(self.grid, self.nav, self.params.track)
            self._grid_key = key
        assert self.nav is not None and self.explorer is not None and self.tracker is not None
        self._rng = rng
        self._max_step_px = float(world_params.agent.max_step)
        self.nav.follower.set_dynamics(world_params.agent)
        self.nav.reset(rng)
        for planner in self.nav._planners.values():
            planner.stats.query_ms.clear()
            planner.stats.query_cpu_ms.clear()
            planner.stats.search_ms.clear()
        self.explorer.reset(rng)
        # The heading turns by heading_smoothing of the gap per step: look until 80 % of it is closed.
        alpha = float(getattr(getattr(world_params, "agent", None), "heading_smoothing", 1.0))
        turn = math.ceil(math.log(0.2) / math.log(1.0 - alpha)) if alpha < 1.0 else 1
        self.explorer.look_steps = max(self.params.frontier.look_steps, turn)
        self._momentum = momentum
        self.tracker.reset()
        self.mode = EXPLORE
        self.decision_s = 0.0
        self.decision_cpu_s = 0.0
        self.n_decisions = 0
        self.mode_counts = {EXPLORE: 0, TRACK: 0}
        self._goal_xy, self._goal_kind = None, "none"
        self._reset_mode()

    def _reset_mode(self) -> None:  # noqa: B027 - optional hook
        """Reset the subclass's mode state."""

    def act(self, view: ExpertView) -> np.ndarray:
        """The env action, float32 (2,) in [-1, 1]: the (dx, dy) displacement divided by the agent's
        ``max_step`` (the planners and the follower work in px)."""
        if self.nav is None:
            raise RuntimeError("call reset(occupancy, world_params, rng) before act()")
        t0, c0 = time.perf_counter(), time.thread_time()
        self.nav.follower.heading = float(view.pose[2])
        action = self._act(view)
        action = np.clip(
            np.nan_to_num(action, nan=0.0), -self.params.follower.max_step, self.params.follower.max_step
        )
        action = action / self._max_step_px
        self.decision_s += time.perf_counter() - t0
        self.decision_cpu_s += time.thread_time() - c0
        self.n_decisions += 1
        self.mode_counts[self.mode] += 1
        return action.astype(np.float32)

    @abstractmethod
    def _act(self, view: ExpertView) -> np.ndarray: ...

    @property
    def goal_xy(self) -> np.ndarray | None:
        """The point [px] the last ``act`` headed for (a copy); None before the first ``act``."""
        return None if self._goal_xy is None else self._goal_xy.copy()

    @property
    def goal_kind(self) -> str:
        """What ``goal_xy`` is: the explorer's ``"frontier"`` / ``"revisit"`` goal or ``"none"`` (no
        candidate: the agent's own position), ``"look"`` (turning the FoV onto a reached frontier), or
        the tracker's ``"viewpoint"`` / ``"mean"`` / ``"hold"`` (close to the mean, nudging toward it)."""
        return self._goal_kind

    def explore_action(self, view: ExpertView) -> np.ndarray:
        assert self.nav is not None and self.explorer is not None
        look = self.explorer.look_target(view)
        if look is not None:
            # Turn the FoV (it follows the motion) onto the frontier just reached: a small step toward it.
            d = look - view.xy
            n = float(np.hypot(*d))
            want = d / n * min(self.params.frontier.look_px, n) if n > 1e-6 else np.zeros(2)
            # Cancel the momentum so that the motion, and with it the heading, points at the interface.
            m = self._momentum
            vel = np.asarray(view.velocity, dtype=np.float64)
            step = np.clip((want - m * vel) / (1.0 - m), -self._max_step_px, self._max_step_px)
            self._goal_xy, self._goal_kind = np.array(look, dtype=np.float64), "look"
            return self.nav.follower.safe(view.xy, vel, step)
        goal = self.explorer.goal(view)
        self._goal_xy, self._goal_kind = np.array(goal, dtype=np.float64), self.explorer.goal_kind
        action, status = self.nav.step(view.xy, np.asarray(view.velocity), goal)
        self.explorer.notify(status)
        return action

    def track_action(self, view: ExpertView, slot: int, use_viewpoint: bool) -> tuple[np.ndarray, NavStatus]:
        assert self.tracker is not None
        out = self.tracker.act(
            view.xy, np.asarray(view.velocity), np.asarray(view.mu[slot], dtype=np.float64), use_viewpoint
        )
        self._goal_xy, self._goal_kind = self.tracker.goal_xy, self.tracker.goal_kind
        return out

    @property
    def rrt_query_ms(self) -> list[float]:
        return self.nav.rrt_query_ms if self.nav is not None else []

    @property
    def rrt_query_cpu_ms(self) -> list[float]:
        return self.nav.rrt_query_cpu_ms if self.nav is not None else []

    @property
    def search_cpu_ms(self) -> list[float]:
        """CPU time [ms] of each grid search this episode (empty with RRT*)."""
        return [ms for p in self.nav._planners.values() for ms in p.stats.search_ms] if self.nav else []

    @property
    def fallback_counts(self) -> dict[str, int]:
        """Fallbacks of this episode per kind (``Navigator.warn``)."""
        return dict(self.nav.fallback_counts) if self.nav is not None else {}
