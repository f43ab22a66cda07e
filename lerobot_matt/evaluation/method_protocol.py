"""``Method``: what an evaluated method is to the evaluation loop.

Its own module so that the method registry (``methods.py``) and the wrappers of a method
(``safety.py``'s shield) both depend on it without depending on each other.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import gymnasium as gym
import numpy as np


@runtime_checkable
class Method(Protocol):
    """``reset(seed)`` at the start of an episode (after ``env.reset``), ``act(obs, env)`` each step."""

    def reset(self, seed: int) -> None: ...

    def act(self, obs: dict[str, np.ndarray], env: gym.Env) -> np.ndarray: ...
