"""Curvature-based look-ahead path follower (pure-pursuit style) for the (dx, dy) action.

The agent is a single integrator with momentum (v' = m v + (1 - m) a), the heading follows the motion.
The follower picks a look-ahead point L px ahead along the path (L shrinks with the clearance, so in
narrow passages it cuts corners less), sets the speed from the pure-pursuit curvature
kappa = 2 sin(alpha) / L (alpha: angle between the current motion and the look-ahead direction), from
the turn angle of the next path vertex and from the wall clearance (slower in narrow places, where the
momentum would carry it into a wall), then checks the predicted next position against the footprint.
If the step would not be safe it retries with shorter look-aheads before the safety filter brakes.

With the env's dynamics set (``set_dynamics``, done by ``Expert.reset``), a step is safe only if the env
itself would accept it: the footprint at the predicted pose, with the predicted heading, checked by the
env's own ``step_agent``. The clearance rule alone let 48 % of the labels of recovery frames within 4 px
of a wall command a move into it (a pose already closer than ``safe_clearance`` accepts any move that
does not lower the centre's clearance, while the rotated footprint's corners reach ~3.5 px out).
"""

from __future__ import annotations

import math

import numpy as np

from lerobot_matt.envs.world import validation as check
from lerobot_matt.envs.world.agent import step_agent
from lerobot_matt.envs.world.params import AgentParams

from .grid import PlanningGrid
from .params import FollowerParams


def _clip_axes(a: np.ndarray, bound: float) -> np.ndarray:
    return np.clip(a, -bound, bound)


class PathFollower:
    """Follows one polyline at a time; ``set_path`` resets the progress cursor.

    Invariant: with ``set_dynamics`` called and ``heading`` set to the agent's heading before each
    decision, every action ``safe`` returns is a move the env accepts (no collision), because the
    last candidate, a full brake, leaves the pose unchanged.
    """

    def __init__(self, grid: PlanningGrid, params: FollowerParams, momentum: float) -> None:
        check.in_range("PathFollower", "momentum", momentum, 0.0, 1.0, high_open=True)
        self.grid = grid
        self.params = params
        self.momentum = momentum
        self.path: np.ndarray | None = None
        self._cum: np.ndarray = np.zeros(1)
        self._seg = 0
        self._s = 0.0
        self.distance_to_path = 0.0
        self.safety_interventions = 0
        self.agent: AgentParams | None = None
        self.heading = 0.0

    def set_dynamics(self, agent: AgentParams) -> None:
        """Check every step with the env's own dynamics and footprint (see the module docstring)."""
        if abs(agent.momentum - self.momentum) > 1e-12:
            raise ValueError(
                f"AgentParams.momentum {agent.momentum!r} differs from the follower's {self.momentum!r}"
            )
        self.agent = agent

    def set_path(self, path: np.ndarray) -> None:
        path = np.asarray(path, dtype=np.float64)
        if path.ndim != 2 or path.shape[1] != 2 or path.shape[0] < 1:
            raise ValueError(f"path must be (N>=1, 2), got {path.shape}")
        if path.shape[0] == 1:
            path = np.vstack([path, path])
        self.path = path
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        self._cum = np.concatenate([[0.0], np.cumsum(seg)])
        self._seg = 0
        self._s = 0.0
        self.distance_to_path = 0.0

    @property
    def remaining(self) -> float:
        return float(self._cum[-1] - self._s) if self.path is not None else 0.0

    def _project(self, p: np.ndarray) -> None:
        assert self.path is not None
        best_d, best_s, best_i = math.inf, self._s, self._seg
        last = min(self._seg + 4, self.path.shape[0] - 1)
        for i in range(self._seg, last):
            a, b = self.path[i], self.path[i + 1]
            ab = b - a
            ll = float(ab @ ab)
            t = 0.0 if ll < 1e-12 else float(np.clip((p - a) @ ab / ll, 0.0, 1.0))
            d = float(np.hypot(*(a + t * ab - p)))
            if d < best_d - 1e-9:
                best_d, best_s, best_i = d, self._cum[i] + t * math.sqrt(ll), i
        self.distance_to_path = best_d
        if best_s >= self._s:
            self._s, self._seg = best_s, best_i

    def _point_at(self, s: float) -> np.ndarray:
        assert self.path is not None
        s = min(max(s, 0.0), float(self._cum[-1]))
        i = int(np.searchsorted(self._cum, s, side="right") - 1)
        i = min(i, self.path.shape[0] - 2)
        seg = self._cum[i + 1] - self._cum[i]
        t = 0.0 if seg < 1e-12 else (s - self._cum[i]) / seg
        return self.path[i] + t * (self.path[i + 1] - self.path[i])

    def _turn_scale(self) -> float:
        """Speed scale for the next vertex with a turn, blended by the distance to it."""
        assert self.path is not None
        p = self.params
        k = self._seg + 1
        if k >= self.path.shape[0] - 1:
            return 1.0
        d_vertex = float(self._cum[k] - self._s)
        if d_vertex > p.turn_slow_radius:
            return 1.0
        u = self.path[k] - self.path[k - 1]
        w = self.path[k + 1] - self.path[k]
        nu, nw = float(np.hypot(*u)), float(np.hypot(*w))
        if nu < 1e-9 or nw < 1e-9:
            return 1.0
        phi = math.acos(float(np.clip(u @ w / (nu * nw), -1.0, 1.0)))
        sharp = 1.0 - 0.75 * phi / math.pi
        f = d_vertex / p.turn_slow_radius
        return f + (1.0 - f) * sharp

    def _clear_scale(self, pos: np.ndarray) -> float:
        p = self.params
        c = self.grid.clearance_at(pos)
        if c >= p.clear_slow:
            return 1.0
        f = max(0.0, (c - p.clear_stop) / (p.clear_slow - p.clear_stop))
        return p.min_clear_scale + (1.0 - p.min_clear_scale) * f

    def act(self, pos: np.ndarray, velocity: np.ndarray) -> tuple[np.ndarray, bool]:
        """Action (2,) float64 and whether the end of the path is reached."""
        if self.path is None:
            return self.safe(pos, velocity, np.zeros(2)), True
        p = self.params
        pos = np.asarray(pos, dtype=np.float64)
        vel = np.asarray(velocity, dtype=np.float64)
        self._project(pos)
        end = self.path[-1]
        to_end = float(np.hypot(*(end - pos)))
        if self.remaining <= p.arrive_radius and to_end <= p.arrive_radius:
            return self.safe(pos, vel, _clip_axes(end - pos, p.max_step) * 0.5), True
        here = self.grid.clearance_at(pos)
        look = min(p.lookahead, max(p.min_lookahead, p.lookahead_gain * here))
        looks = [look]
        if p.min_lookahead < p.lookahead:
            while looks[-1] > p.min_lookahead:
                looks.append(max(p.min_lookahead, 0.5 * looks[-1]))
            looks.append(0.0)  # back onto the path (its nearest point), e.g. after cutting a corner
        action = np.zeros(2)
        for look in looks:
            action, done = self._pursue(pos, vel, end, to_end, look)
            if done:
                return self.safe(pos, vel, np.zeros(2)), True
            if self._ok(pos, vel, action, here):
                break
        return self.safe(pos, vel, action), False

    def _pursue(
        self, pos: np.ndarray, vel: np.ndarray, end: np.ndarray, to_end: float, look: float
    ) -> tuple[np.ndarray, bool]:
        """Pure-pursuit action toward the point ``look`` px ahead (and True if already at the end)."""
        p = self.params
        target = self._point_at(self._s + look)
        d = target - pos
        nd = float(np.hypot(*d))
        if nd < 1e-6 and look == 0.0:
            return np.zeros(2), False  # already on the path: nothing to correct
        look = max(look, p.min_lookahead)
        if nd < 1e-6:
            target, d = end, end - pos
            nd = float(np.hypot(*d))
            if nd < 1e-6:
                return np.zeros(2), True
        direction = d / nd
        speed_now = float(np.hypot(*vel))
        if speed_now > 0.5:
            cos_a = float(np.clip(vel @ direction / speed_now, -1.0, 1.0))
            sin_a = math.sqrt(max(0.0, 1.0 - cos_a * cos_a)) if cos_a > 0 else 1.0
        else:
            sin_a = 0.0
        kappa = 2.0 * sin_a / look
        speed = p.max_step / (1.0 + p.curvature_gain * kappa * look)
        speed *= self._turn_scale() * self._clear_scale(pos)
        speed = max(speed, p.min_speed)
        speed = min(speed, p.max_step, self.remaining + to_end)
        return _clip_axes(direction * speed, p.max_step), False

    def _ok(self, pos: np.ndarray, vel: np.ndarray, cand: np.ndarray, here: float) -> bool:
        """Whether the predicted next position (and the swept segment, which the env checks too)
        keeps the footprint clear; from a pose that is already too close (narrow spawn), any
        non-worsening move is fine."""
        p = self.params
        m = self.momentum
        nxt = pos + m * vel + (1.0 - m) * cand
        c = self.grid.clearance_at(nxt)
        ok = c >= p.safe_clearance and self.grid.segment_clear(pos, nxt, p.safe_clearance)
        ok = ok or (here < p.safe_clearance and c >= here and c > 0.0)
        if ok and self.agent is not None:
            pose = np.array([pos[0], pos[1], self.heading])
            ok = not step_agent(pose, vel, cand, self.grid.free, self.agent).collided
        return ok

    def safe(self, pos: np.ndarray, velocity: np.ndarray, action: np.ndarray) -> np.ndarray:
        """Return ``action`` if the predicted next position keeps the footprint clear, else a safer one.

        Candidates: the action, half of it, then a full brake (v' = 0, always feasible because the
        velocity is a convex combination of clipped actions), which keeps the current pose.
        """
        p = self.params
        m = self.momentum
        pos = np.asarray(pos, dtype=np.float64)
        vel = np.asarray(velocity, dtype=np.float64)
        here = self.grid.clearance_at(pos)
        brake = _clip_axes(-m * vel / (1.0 - m), p.max_step)
        for k, cand in enumerate((action, 0.5 * action, brake)):
            if k == 2 or self._ok(pos, vel, cand, here):
                if k > 0:
                    self.safety_interventions += 1
                return np.asarray(cand, dtype=np.float64)
        return brake  # pragma: no cover - the loop always returns

    def escape(self, pos: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Move up the clearance gradient (used when no planning cell is reachable from the pose)."""
        g = self.grid
        x, y = int(np.rint(pos[0])), int(np.rint(pos[1]))
        x0, x1 = max(x - 2, 0), min(x + 2, g.width - 1)
        y0, y1 = max(y - 2, 0), min(y + 2, g.height - 1)
        gx = float(g.dist[min(max(y, 0), g.height - 1), x1] - g.dist[min(max(y, 0), g.height - 1), x0])
        gy = float(g.dist[y1, min(max(x, 0), g.width - 1)] - g.dist[y0, min(max(x, 0), g.width - 1)])
        n = math.hypot(gx, gy)
        step = np.zeros(2) if n < 1e-9 else np.array([gx, gy]) / n * min(self.params.max_step, 3.0)
        return self.safe(pos, velocity, step)
