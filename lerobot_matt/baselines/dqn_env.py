"""The DQN's training env: ``lerobot_matt/Tracking-v0`` + compact observation + 16 discrete actions."""

from __future__ import annotations

import gymnasium as gym

from lerobot_matt._registration import GYM_ID, register_gym
from lerobot_matt.baselines.discrete_actions import DiscreteActionWrapper
from lerobot_matt.baselines.dqn_config import DqnConfig
from lerobot_matt.baselines.dqn_observation import DqnObservationWrapper


def make_dqn_env(config: DqnConfig, map_spec: str) -> gym.Env:
    """One training env on ``map_spec``; the reward is the env's own (the paper's DQN reward)."""
    register_gym()
    env = gym.make(
        GYM_ID,
        map=map_spec,
        preset=config.env_preset,
        collision_mode=config.collision_mode,
        max_episode_steps=config.max_episode_steps,
    )
    env = DqnObservationWrapper(env, config.ego_pool)
    return DiscreteActionWrapper(env)
