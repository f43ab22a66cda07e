"""The DQN baseline's discrete action set (the paper's adaptation of Jeong et al.).

Sixteen displacement commands ``(vx, vy)`` with both components in ``{-10, -5, 5, 10}`` px; there is no
"stay" action (as in the reference). The env's action is the displacement as a fraction of
``AgentParams.max_step`` (``Box(-1, 1)``, docs/env.md), so an index maps to ``ACTION_TABLE[i] /
max_step``. The wrapper only translates the index: the reward is the env's own
``-0.1 * sum_{j in I^(D)} log det Sigma_j``, passed through untouched.
"""

from __future__ import annotations

import itertools
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

ACTION_COMPONENTS: tuple[float, ...] = (-10.0, -5.0, 5.0, 10.0)

# Row i = (vx, vy) of action i in px; vx varies slowest, so index = 4 * ix + iy.
ACTION_TABLE: np.ndarray = np.array(list(itertools.product(ACTION_COMPONENTS, repeat=2)), dtype=np.float32)
ACTION_TABLE.setflags(write=False)


def discrete_to_px(index: int | np.integer) -> np.ndarray:
    """Map an action index in ``[0, 16)`` to its ``(2,) float32`` displacement in px (a fresh copy)."""
    i = int(index)
    if not 0 <= i < len(ACTION_TABLE):
        raise ValueError(f"action index must be in [0, {len(ACTION_TABLE)}), got {index!r}")
    return ACTION_TABLE[i].copy()


def discrete_to_env_action(index: int | np.integer, max_step_px: float) -> np.ndarray:
    """The env action (fraction of ``max_step_px`` per axis, in [-1, 1]) of an action index."""
    if not max_step_px >= float(np.abs(ACTION_TABLE).max()):
        raise ValueError(
            f"max_step_px={max_step_px} is below the largest DQN action component "
            f"{float(np.abs(ACTION_TABLE).max())} px: the action table would be clipped"
        )
    return (discrete_to_px(index) / np.float32(max_step_px)).astype(np.float32)


def env_max_step_px(env: gym.Env) -> float:
    """``AgentParams.max_step`` of a tracking env (px per unit of its normalised action)."""
    params = getattr(env.unwrapped, "params", None)
    if params is None:
        raise ValueError(f"{env.unwrapped!r} has no 'params' (WorldParams): not a lerobot_matt tracking env")
    return float(params.agent.max_step)


class DiscreteActionWrapper(gym.ActionWrapper):
    """Expose the tracking env as ``Discrete(16)`` over :data:`ACTION_TABLE` (px, scaled to its units)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        space = env.action_space
        if not (isinstance(space, spaces.Box) and space.shape == (2,)):
            raise ValueError(f"env.action_space must be a Box of shape (2,), got {space!r}")
        if not (np.all(space.low == -1.0) and np.all(space.high == 1.0)):
            raise ValueError(
                f"env.action_space must be the normalised Box(-1, 1) of the contract, got {space!r}"
            )
        self.max_step_px = env_max_step_px(env)
        discrete_to_env_action(0, self.max_step_px)  # validates max_step against the table
        self.action_space = spaces.Discrete(len(ACTION_TABLE))

    def action(self, action: Any) -> np.ndarray:
        return discrete_to_env_action(np.asarray(action).item(), self.max_step_px)
