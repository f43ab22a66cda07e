"""The agent's momentum identified online from the observed poses and the executed commands
(``--policy.safe_identify_momentum``), so that safe sampling predicts a chunk's motion with the dynamics
of the env it runs in rather than the training data's.

Model (``lerobot_matt.envs.world.agent.step_agent``): v_t = m v_{t-1} + (1 - m) c_t, with c_t the
executed command in px (clipped to +-max_step per axis) and v_t the observed displacement p_t - p_{t-1}
(v_0 = 0 at an episode start). Hence v_t - c_t = m (v_{t-1} - c_t), and the least-squares m over the
steps seen so far is sum <v_t - c_t, v_{t-1} - c_t> / sum |v_{t-1} - c_t|^2, shrunk towards the
training data's momentum by a prior worth ``PRIOR_STEPS`` full-size steps (before any evidence the
estimate is the training data's momentum).

Invariants: the estimate lies in [0, MAX_MOMENTUM]; a step whose observed displacement is zero while a
move was commanded (a move the env rejected: its momentum state still changed) adds no evidence, and
neither does the step after it (the observed displacement then no longer equals the env's velocity).
A brake to a standstill looks the same and is left out too, which only loses evidence.

Shapes: B batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

# The prior's weight, in full-size steps (max_step_px in both axes). The observed poses are exact up to
# float32 rounding (1e-4 px), so a weak prior suffices: a command that changes by 1 px already outweighs
# it. A constant command with a steady velocity adds no evidence (the lever v_{t-1} - c_t is zero).
PRIOR_STEPS = 0.01
# fallback_chunk's brake divides by 1 - m.
MAX_MOMENTUM = 0.95
# Below this displacement [px] a commanded move counts as rejected.
STILL_PX = 1e-6


@dataclass
class MomentumEstimate:
    """Per-episode evidence for one batch of envs (the policy's state; cleared by ``reset``)."""

    prior: float
    max_step_px: float
    num: Tensor | None = None  # (B,) sum <v_t - c_t, v_{t-1} - c_t>
    den: Tensor | None = None  # (B,) sum |v_{t-1} - c_t|^2
    pose: Tensor | None = None  # (B, 2) the pose of the last call
    displacement: Tensor | None = None  # (B, 2) v_{t-1}
    trusted: Tensor | None = None  # (B,) v_{t-1} equals the env's velocity
    command: Tensor | None = None  # (B, 2) px, the command executed since the last call

    def observe(self, pose: Tensor) -> None:
        """pose (B, 2) world px of the current frame: adds the step from the last call's pose."""
        if self.pose is None or self.command is None or self.pose.shape != pose.shape:
            self._restart(pose)
            return
        assert self.displacement is not None and self.trusted is not None
        assert self.num is not None and self.den is not None
        v = pose - self.pose  # (B, 2)
        c = self.command
        residual, lever = v - c, self.displacement - c  # (B, 2) each
        moved = v.abs().sum(dim=-1) > STILL_PX
        rejected = ~moved & (c.abs().sum(dim=-1) > STILL_PX)
        use = self.trusted & ~rejected  # (B,)
        self.num = self.num + torch.where(use, (residual * lever).sum(dim=-1), torch.zeros_like(self.num))
        self.den = self.den + torch.where(use, (lever * lever).sum(dim=-1), torch.zeros_like(self.den))
        self.pose, self.displacement, self.trusted = pose, v, ~rejected
        self.command = None

    def executed(self, action: Tensor) -> None:
        """action (B, 2) normalised (the env's action units): the command for the next step."""
        self.command = action.clamp(-1.0, 1.0) * self.max_step_px

    def momentum(self) -> Tensor:
        """(B,) the current estimate; needs a pose (``observe``) first."""
        if self.num is None or self.den is None:
            raise RuntimeError("MomentumEstimate.momentum: observe a pose first")
        weight = PRIOR_STEPS * 2.0 * self.max_step_px**2
        return ((self.num + self.prior * weight) / (self.den + weight)).clamp(0.0, MAX_MOMENTUM)

    def _restart(self, pose: Tensor) -> None:
        b = pose.shape[0]
        self.num = pose.new_zeros(b)
        self.den = pose.new_zeros(b)
        self.pose = pose
        self.displacement = torch.zeros_like(pose)  # the env starts an episode at rest
        self.trusted = torch.ones(b, dtype=torch.bool, device=pose.device)
        self.command = None
