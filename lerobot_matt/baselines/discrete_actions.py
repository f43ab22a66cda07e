"""The DQN baseline's discrete action set (the paper's adaptation of Jeong et al.).

Sixteen displacement commands ``(vx, vy)`` with both components in ``{-10, -5, 5, 10}`` px; there is no
"stay" action (as in the reference). The wrapper only translates the index: the reward is the env's own
``-0.1 * sum_{j in I^(D)} log det Sigma_j``, passed through untouched.
"""

from __future__ import annotations

import itertools
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

ACTION_COMPONENTS: tuple[float, ...] = (-10.0, -5.0, 5.0, 10.0)

# Row i = (vx, vy) of action i; vx varies slowest, so index = 4 * ix + iy.
ACTION_TABLE: np.ndarray = np.array(list(itertools.product(ACTION_COMPONENTS, repeat=2)), dtype=np.float32)
ACTION_TABLE.setflags(write=False)


def discrete_to_continuous(index: int | np.integer) -> np.ndarray:
    """Map an action index in ``[0, 16)`` to its ``(2,) float32`` displacement (a fresh copy)."""
    i = int(index)
    if not 0 <= i < len(ACTION_TABLE):
        raise ValueError(f"action index must be in [0, {len(ACTION_TABLE)}), got {index!r}")
    return ACTION_TABLE[i].copy()


class DiscreteActionWrapper(gym.ActionWrapper):
    """Expose the continuous ``(dx, dy)`` tracking env as ``Discrete(16)`` over :data:`ACTION_TABLE`."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        space = env.action_space
        if not (isinstance(space, spaces.Box) and space.shape == (2,)):
            raise ValueError(f"env.action_space must be a Box of shape (2,), got {space!r}")
        if np.any(space.low > ACTION_TABLE.min(axis=0)) or np.any(space.high < ACTION_TABLE.max(axis=0)):
            raise ValueError(
                f"env.action_space bounds low={space.low}, high={space.high} do not contain the DQN "
                f"action table components {ACTION_COMPONENTS}"
            )
        self.action_space = spaces.Discrete(len(ACTION_TABLE))

    def action(self, action: Any) -> np.ndarray:
        return discrete_to_continuous(np.asarray(action).item())
