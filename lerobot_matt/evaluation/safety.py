"""A collision shield around any evaluation method (rows ``matt_diff_shield``, ``bc_shield``).

The paper names missing safety guarantees as MATT-Diff's main failure mode (collisions end episodes; the
released policy froze at a wall in 19 of 20 episodes) and proposes a constrained inference layer as
future work. This is its minimal form: the agent knows the map (the paper's assumption) and its own
pose and momentum, so a commanded move that would hit a wall is replaced by the nearest safe one: the
same direction shortened, then turned by growing angles, then a full stop. The shielded rows are
reported next to the unshielded ones, never instead of them.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from lerobot_matt.envs.world.agent import step_agent
from lerobot_matt.evaluation.method_protocol import Method

SCALES = (1.0, 0.5, 0.25)
TURNS_DEG = (30.0, 60.0, 90.0, 120.0, 150.0, 180.0)


def _rotate(a: np.ndarray, deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([c * a[0] - s * a[1], s * a[0] + c * a[1]])


def candidate_actions(action: np.ndarray) -> list[np.ndarray]:
    """The replacements tried in order (normalised env actions, clipped to [-1, 1])."""
    out = [action * s for s in SCALES]
    for deg in TURNS_DEG:
        out += [_rotate(action, deg), _rotate(action, -deg)]
    return [np.clip(a, -1.0, 1.0) for a in out]


class SafetyShield:
    """Wraps a ``Method``; ``interventions`` counts the steps whose action was replaced."""

    def __init__(self, base: Method) -> None:
        self.base = base
        self.interventions = 0

    def reset(self, seed: int) -> None:
        self.interventions = 0
        self.base.reset(seed)

    def act(self, obs: dict[str, np.ndarray], env: gym.Env) -> np.ndarray:
        action = np.asarray(self.base.act(obs, env), dtype=np.float64)
        u: Any = env.unwrapped
        state, agent, free = u.world_state, u.params.agent, u.occupancy.free

        def collides(a: np.ndarray) -> bool:
            return step_agent(state.pose, state.velocity, a * agent.max_step, free, agent).collided

        if state.frozen or not collides(action):
            return action.astype(np.float32)
        self.interventions += 1
        for candidate in candidate_actions(action):
            if not collides(candidate):
                return candidate.astype(np.float32)
        # Cancel the momentum: v' = m v + (1 - m) a = 0, so the agent does not move at all.
        m = agent.momentum
        stop = -m * np.asarray(state.velocity) / (1 - m) / agent.max_step if m > 0 else np.zeros(2)
        return np.clip(stop, -1.0, 1.0).astype(np.float32)
