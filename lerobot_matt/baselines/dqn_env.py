"""The DQN's training env: ``lerobot_matt/Tracking-v0`` + compact observation + 16 discrete actions."""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym

from lerobot_matt._registration import GYM_ID, register_gym
from lerobot_matt.baselines.discrete_actions import DiscreteActionWrapper
from lerobot_matt.baselines.dqn_config import DqnConfig
from lerobot_matt.baselines.dqn_observation import DqnObservationWrapper


class CollisionPenaltyWrapper(gym.Wrapper):
    """Subtract ``penalty`` on steps whose move hit a wall (``info["collided"]``).

    Deliberately not part of the paper's reward; off (0) by default. The env's own reward is kept in
    ``info["env_reward"]`` so the paper's quantity stays visible.
    """

    def __init__(self, env: gym.Env, penalty: float) -> None:
        super().__init__(env)
        self.penalty = float(penalty)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["env_reward"] = reward
        if info["collided"]:
            reward = float(reward) - self.penalty
        return obs, reward, terminated, truncated, info


def make_dqn_env(config: DqnConfig, map_spec: str) -> gym.Env:
    """One training env on ``map_spec``; the reward is the env's own (the paper's DQN reward), minus
    ``config.collision_penalty`` on collisions when that is non-zero."""
    register_gym()
    env = gym.make(
        GYM_ID,
        map=map_spec,
        preset=config.env_preset,
        collision_mode=config.collision_mode,
        max_episode_steps=config.max_episode_steps,
    )
    if config.collision_penalty:
        env = CollisionPenaltyWrapper(env, config.collision_penalty)
    env = DqnObservationWrapper(env, config.ego_pool)
    return DiscreteActionWrapper(env)
