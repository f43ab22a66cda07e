"""Agent dynamics: single integrator with momentum, heading smoothing and a square footprint."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lerobot_matt.envs.world.params import AgentParams


def wrap_angle(a: float) -> float:
    """Wrap to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def footprint_collides(points: np.ndarray, theta: float, free: np.ndarray, footprint_px: int) -> bool:
    """Whether a footprint (4 corners of the square rotated by ``theta``, rounded to cells) placed at any
    of ``points`` (P, 2) touches an obstacle or leaves the map."""
    h, w = free.shape
    half = footprint_px / 2
    c, s = math.cos(theta), math.sin(theta)
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    off = np.stack([c * corners[:, 0] - s * corners[:, 1], s * corners[:, 0] + c * corners[:, 1]], axis=1)
    cells = np.rint(points[:, None, :] + off[None, :, :]).reshape(-1, 2).astype(np.int64)
    cx, cy = cells[:, 0], cells[:, 1]
    if cx.min() < 0 or cy.min() < 0 or cx.max() >= w or cy.max() >= h:
        return True
    return not bool(free[cy, cx].all())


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
        t = np.arange(1, n + 1) / n
        pts = np.stack([x + t * vx, y + t * vy], axis=1)
    else:
        pts = np.array([[nx, ny]])
    collided = footprint_collides(pts, th_new, free, params.footprint_px)
    new_vel = np.array([vx, vy])
    if collided:
        return AgentStep(pose=np.array([x, y, th]), velocity=new_vel, collided=True)
    return AgentStep(pose=np.array([nx, ny, th_new]), velocity=new_vel, collided=False)
