"""Factories for the baseline tests: tracking envs, DQN configs and tiny trained DQN checkpoints."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest

import lerobot_matt  # noqa: F401  (registers the gym id)
from lerobot_matt._registration import GYM_ID
from lerobot_matt.baselines.dqn_config import DqnConfig

SMALL_MAP = "procedural-roomy:3"  # a fixed roomy plan (procedural:3 may be tight or roomy)

# Sizes that keep a few hundred training steps to seconds on one CPU thread.
TINY_DQN: dict[str, Any] = {
    "map_embed_dim": 32,
    "target_dim": 16,
    "net_arch": (32,),
    "buffer_size": 500,
    "learning_starts": 64,
    "batch_size": 16,
    "train_freq": 4,
    "target_update_interval": 100,
    "max_episode_steps": 150,
}


@pytest.fixture
def make_env() -> Callable[..., gym.Env]:
    def _make(map_spec: str = SMALL_MAP, preset: str = "paper", **kwargs: Any) -> gym.Env:
        return gym.make(GYM_ID, map=map_spec, preset=preset, **kwargs)

    return _make


@pytest.fixture
def make_dqn_config() -> Callable[..., DqnConfig]:
    def _make(**overrides: Any) -> DqnConfig:
        kwargs: dict[str, Any] = {"maps": (SMALL_MAP,), "timesteps": 300, **TINY_DQN}
        kwargs.update(overrides)
        return DqnConfig(**kwargs)

    return _make


@pytest.fixture(scope="module")
def trained_checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A DQN trained for 300 steps on two small procedural maps (shared by the tests of a module)."""
    import torch

    from lerobot_matt.baselines.dqn_training import train_dqn

    torch.set_num_threads(1)
    config = DqnConfig(maps=(SMALL_MAP, "procedural-roomy:4"), timesteps=300, seed=7, **TINY_DQN)
    out = tmp_path_factory.mktemp("dqn") / "ckpt"
    train_dqn(config, out, progress=False)
    return out
