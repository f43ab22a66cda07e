"""Tracking one target belief N(mu, Sigma): drive to a viewpoint, then hold it in the FoV.

The heading follows the motion direction, so "looking at" the target means moving toward it: close
to the mean with line of sight the agent holds a standoff distance and nudges toward the mean, which
turns its FoV onto it without driving into it.
"""

from __future__ import annotations

import math

import numpy as np

from .grid import PlanningGrid
from .navigator import Navigator, NavStatus
from .params import TrackParams


def viewpoint(
    grid: PlanningGrid, mu: np.ndarray, xy_agent: np.ndarray, params: TrackParams, component: int
) -> np.ndarray | None:
    """Nearest point to the agent on the standoff circle around ``mu`` that is plannable (level 0,
    the agent's component) and sees ``mu``; None if no such point."""
    best, best_d = None, math.inf
    for k in range(params.n_viewpoints):
        ang = 2.0 * math.pi * k / params.n_viewpoints
        p = mu + params.standoff_px * np.array([math.cos(ang), math.sin(ang)])
        if not grid.in_map(p) or grid.component(0, p) != component or component == 0:
            continue
        if not grid.line_of_sight(p, mu):
            continue
        d = float(np.hypot(*(p - xy_agent)))
        if d < best_d:
            best, best_d = p, d
    return best


class Tracker:
    """Per-step tracking action toward one target belief."""

    def __init__(self, grid: PlanningGrid, nav: Navigator, params: TrackParams) -> None:
        self.grid = grid
        self.nav = nav
        self.params = params
        self._vp: np.ndarray | None = None
        self._vp_mu: np.ndarray | None = None
        self.holding = False
        self.goal_xy: np.ndarray | None = None  # what the last act headed for, and its kind
        self.goal_kind = "none"

    def reset(self) -> None:
        self._vp = None
        self._vp_mu = None
        self.holding = False
        self.goal_xy, self.goal_kind = None, "none"

    def act(
        self, xy: np.ndarray, velocity: np.ndarray, mu: np.ndarray, use_viewpoint: bool
    ) -> tuple[np.ndarray, NavStatus]:
        p = self.params
        g = self.grid
        mu = g.clip_to_map(mu)
        d = float(np.hypot(*(mu - xy)))
        if d <= p.hold_radius_px and g.line_of_sight(xy, mu):
            self.holding = True
            self.goal_xy, self.goal_kind = mu, "hold"
            self.nav.clear()
            direction = (mu - xy) / max(d, 1e-9)
            speed = min(self.nav.params.follower.max_step, max(p.nudge_px, 0.5 * (d - p.standoff_px)))
            return self.nav.follower.safe(xy, velocity, direction * speed), NavStatus()
        self.holding = False
        goal, kind = mu, "mean"
        if use_viewpoint:
            if self._vp is None or self._vp_mu is None or float(np.hypot(*(mu - self._vp_mu))) > 10.0:
                comp = g.component(0, xy)
                if comp == 0:
                    near = g.nearest_valid(0, xy)
                    comp = g.component(0, near[0]) if near is not None else 0
                self._vp = viewpoint(g, mu, xy, p, comp)
                self._vp_mu = mu.copy()
            if self._vp is not None:
                goal, kind = self._vp, "viewpoint"
        self.goal_xy, self.goal_kind = goal.copy(), kind
        return self.nav.step(xy, velocity, goal)
