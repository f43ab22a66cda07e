"""Agent dynamics: single integrator with momentum, heading smoothing and a square footprint."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lerobot_matt.envs.world.params import AgentParams


def wrap_angle(a: float) -> float:
    """Wrap to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def footprint_collides(
    points: Sequence[tuple[float, float]] | np.ndarray, theta: float, free: np.ndarray, footprint_px: int
) -> bool:
    """Whether a footprint (4 corners of the square rotated by ``theta``, rounded half-to-even to cells)
    placed at any of ``points`` (P, 2) touches an obstacle or leaves the map."""
    h, w = free.shape
    half = footprint_px / 2
    c, s = math.cos(theta), math.sin(theta)
    offsets = [
        (c * dx - s * dy, s * dx + c * dy)
        for dx, dy in ((-half, -half), (half, -half), (half, half), (-half, half))
    ]
    # Plain Python: a step checks at most ~60 cells, far below numpy's per-call overhead.
    for px, py in points:
        for ox, oy in offsets:
            cx, cy = round(px + ox), round(py + oy)
            if cx < 0 or cy < 0 or cx >= w or cy >= h or not free[cy, cx]:
                return True
    return False


@dataclass(frozen=True)
class AgentStep:
    pose: np.ndarray
    velocity: np.ndarray
    collided: bool


def step_agent(
    pose: np.ndarray, velocity: np.ndarray, action: np.ndarray, free: np.ndarray, params: AgentParams
) -> AgentStep:
    """One move. ``action`` = (dx, dy) px, clipped to ``params.max_step``; a colliding move is rejected
    (pose and heading unchanged) while the momentum state is still updated, as in the reference."""
    ax = min(max(float(action[0]), -params.max_step), params.max_step)
    ay = min(max(float(action[1]), -params.max_step), params.max_step)
    m = params.momentum
    if m > 0:
        vx, vy = m * float(velocity[0]) + (1 - m) * ax, m * float(velocity[1]) + (1 - m) * ay
    else:
        vx, vy = ax, ay
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    if abs(vx) + abs(vy) > 1e-6:
        th_new = wrap_angle(th + params.heading_smoothing * wrap_angle(math.atan2(vy, vx) - th))
    else:
        th_new = th
    nx, ny = x + vx, y + vy
    if params.swept_collision:
        n = max(1, math.ceil(math.hypot(vx, vy)))
        pts = [(x + i / n * vx, y + i / n * vy) for i in range(1, n + 1)]
    else:
        pts = [(nx, ny)]
    collided = footprint_collides(pts, th_new, free, params.footprint_px)
    new_vel = np.array([vx, vy])
    if collided:
        return AgentStep(pose=np.array([x, y, th]), velocity=new_vel, collided=True)
    return AgentStep(pose=np.array([nx, ny, th_new]), velocity=new_vel, collided=False)
