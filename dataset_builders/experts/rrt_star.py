"""RRT* through OMPL 2.0.x on a boolean planning grid.

OMPL objects are not picklable, so they are built lazily, inside the process that plans (the dataset
builder runs experts in worker processes). Every query reseeds OMPL's global RNG with a seed drawn
from the episode's numpy Generator and stops on an iteration budget, never on a clock, so the same
seed gives the same path bit for bit.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .params import RrtParams

logger = logging.getLogger(__name__)


@dataclass
class RrtStats:
    """Per-query wall and CPU times [ms] and outcome counters of a path planner (RRT* or the grid
    search); ``search_ms`` holds the CPU time of each grid search (several queries may share one)."""

    query_ms: list[float] = field(default_factory=list)
    query_cpu_ms: list[float] = field(default_factory=list)
    search_ms: list[float] = field(default_factory=list)
    solved: int = 0
    failed: int = 0
    retried: int = 0

    def record(self, t0: float, c0: float, solved: bool) -> None:
        """Close a query started at ``perf_counter() == t0``, ``thread_time() == c0``."""
        self.query_ms.append(1e3 * (time.perf_counter() - t0))
        self.query_cpu_ms.append(1e3 * (time.thread_time() - c0))
        if solved:
            self.solved += 1
        else:
            self.failed += 1


def _import_ompl() -> tuple[Any, Any, Any]:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    # setSeed after the RNGs exist prints an error (it still reseeds); OMPL logs cannot reach Python.
    ou.setLogLevel(ou.LOG_NONE)
    return ob, og, ou


class RrtStarPlanner:
    """RRT* queries in continuous coarse-cell coordinates on ``valid[cy, cx]``.

    The validity callback reads a flattened Python list built once per grid (fastest lookup from a
    nanobind callback) and returns a real ``bool`` as OMPL 2.0 requires.
    """

    def __init__(self, valid: np.ndarray, flat: list[bool], params: RrtParams, cell: int) -> None:
        self.valid = valid
        self.height, self.width = valid.shape
        self.params = params
        self.cell = cell
        self._flat = flat
        self._ompl: tuple[Any, Any, Any] | None = None
        self._space: Any = None
        self.stats = RrtStats()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_ompl"] = None
        state["_space"] = None
        return state

    def _is_valid(self, s: Any) -> bool:
        x, y = s[0], s[1]
        if x < 0.0 or y < 0.0:
            return False
        ix, iy = int(x), int(y)
        if ix >= self.width or iy >= self.height:
            return False
        return self._flat[iy * self.width + ix]

    def _lazy(self) -> tuple[Any, Any, Any]:
        if self._ompl is None:
            self._ompl = _import_ompl()
            ob = self._ompl[0]
            space = ob.RealVectorStateSpace(2)
            bounds = ob.RealVectorBounds(2)
            bounds.setLow(0, 0.0)
            bounds.setHigh(0, self.width - 1e-6)
            bounds.setLow(1, 0.0)
            bounds.setHigh(1, self.height - 1e-6)
            space.setBounds(bounds)
            self._space = space
        return self._ompl

    def plan(self, start: np.ndarray, goal: np.ndarray, seed: int) -> np.ndarray | None:
        """Path (N, 2) in coarse coordinates from ``start`` to ``goal`` (both valid), or None."""
        t0, c0 = time.perf_counter(), time.thread_time()
        path = self._solve(start, goal, seed, self.params.max_iterations)
        if path is None:
            self.stats.retried += 1
            path = self._solve(start, goal, seed + 1, self.params.retry_iterations)
        self.stats.record(t0, c0, path is not None)
        return path

    def _solve(self, start: np.ndarray, goal: np.ndarray, seed: int, n_iter: int) -> np.ndarray | None:
        ob, og, ou = self._lazy()
        space = self._space
        ou.RNG.setSeed(int(seed))
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(self._is_valid)
        # At most one coarse cell: a motion cannot skip a whole invalid cell.
        si.setStateValidityCheckingResolution(self.params.check_resolution_cells / space.getMaximumExtent())
        ss = og.SimpleSetup(si)
        s = space.allocState()
        s[0], s[1] = float(start[0]), float(start[1])
        g = space.allocState()
        g[0], g[1] = float(goal[0]), float(goal[1])
        ss.setStartAndGoalStates(s, g, self.params.goal_tolerance_px / self.cell)
        objective = ob.PathLengthOptimizationObjective(si)
        straight = math.hypot(float(goal[0] - start[0]), float(goal[1] - start[1]))
        threshold = self.params.cost_ratio * straight if math.isfinite(self.params.cost_ratio) else math.inf
        objective.setCostThreshold(ob.Cost(threshold))  # before setup(): OMPL ignores a threshold set later
        ss.setOptimizationObjective(objective)
        planner = og.RRTstar(si)
        planner.setRange(self.params.range_px / self.cell)
        planner.setGoalBias(self.params.goal_bias)
        ss.setPlanner(planner)
        counter = [0]

        def stop() -> bool:
            counter[0] += 1
            return counter[0] > n_iter

        ss.solve(ob.PlannerTerminationCondition(stop))
        if not ss.haveExactSolutionPath():
            return None
        # Copy before anything else touches ss: getSolutionPath() is a reference into it.
        path_obj = og.PathGeometric(ss.getSolutionPath())
        return np.array([[st[0], st[1]] for st in path_obj.getStates()], dtype=np.float64)
