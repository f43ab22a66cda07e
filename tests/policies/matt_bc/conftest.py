"""Factories for the BC tests: configs, observation frames/windows, and a tiny LeRobot dataset."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_STATE

import lerobot_matt  # noqa: F401  (registers matt_bc)
from lerobot_matt.policies.matt_bc.configuration_matt_bc import MattBcConfig
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

from ..tiny_policy import TINY_ENCODERS, random_window

K_SLOTS = 6
MAP_SIZE = 128

TINY: dict[str, Any] = {**TINY_ENCODERS, "head_hidden_dims": (32,)}


def policy_features(n_slots: int = K_SLOTS) -> dict[str, PolicyFeature]:
    return {
        OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(3,)),
        OBS_TARGETS: PolicyFeature(type=FeatureType.STATE, shape=(n_slots, 5)),
        OBS_TARGET_MASK: PolicyFeature(type=FeatureType.STATE, shape=(n_slots,)),
        OBS_EGO_MAP: PolicyFeature(type=FeatureType.STATE, shape=(4, MAP_SIZE, MAP_SIZE)),
    }


@pytest.fixture
def make_config() -> Callable[..., MattBcConfig]:
    def _make(tiny: bool = True, **overrides: Any) -> MattBcConfig:
        kwargs: dict[str, Any] = {
            "input_features": policy_features(),
            "output_features": {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(2,))},
            "device": "cpu",
        }
        if tiny:
            kwargs.update(TINY)
        kwargs.update(overrides)
        return MattBcConfig(**kwargs)

    return _make


def random_frame(gen: torch.Generator, batch: int) -> dict[str, torch.Tensor]:
    """One world-frame observation per sample: state (B, 3), targets (B, K, 5), mask (B, K),
    ego map (B, 4, S, S)."""
    pos = torch.rand(batch, 2, generator=gen) * 400
    theta = (torch.rand(batch, 1, generator=gen) * 2 - 1) * torch.pi
    mu = torch.rand(batch, K_SLOTS, 2, generator=gen) * 400
    var = 4 + torch.rand(batch, K_SLOTS, 2, generator=gen) * 2000
    targets = torch.cat([mu, var[..., :1], torch.zeros(batch, K_SLOTS, 1), var[..., 1:]], dim=-1)
    mask = (torch.rand(batch, K_SLOTS, generator=gen) > 0.4).float()
    ego = (torch.rand(batch, 4, MAP_SIZE, MAP_SIZE, generator=gen) > 0.7).float()
    return {
        OBS_STATE: torch.cat([pos, theta], -1),
        OBS_TARGETS: targets,
        OBS_TARGET_MASK: mask,
        OBS_EGO_MAP: ego,
    }


@pytest.fixture
def make_frame() -> Callable[..., dict[str, torch.Tensor]]:
    def _make(batch: int = 2, seed: int = 0) -> dict[str, torch.Tensor]:
        return random_frame(torch.Generator().manual_seed(seed), batch)

    return _make


@pytest.fixture
def make_window() -> Callable[..., dict[str, torch.Tensor]]:
    """Training-style batch: every observation key (B, T_o, ...), action (B, H, 2), action_is_pad (B, H)."""

    def _make(config: MattBcConfig, batch: int = 2, seed: int = 0) -> dict[str, torch.Tensor]:
        return random_window(random_frame, config.n_obs_steps, config.horizon, batch, seed)

    return _make


def write_tiny_dataset(root: Path, n_episodes: int = 2, n_frames: int = 16, seed: int = 0) -> Path:
    """A LeRobotDataset v3 with the real features of dataset_builders (uint8 ego map codes).

    The agent heads for the first target (a learnable, non-constant expert) so that stats are sane;
    actions are env actions (fractions of the 10 px max_step, docs/CONTRACT.md).
    """
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_matt.dataset_builders.features import dataset_features, encode_ego_map

    features = dataset_features(K_SLOTS)
    # Take the reward / done names from the builder's spec (whatever it calls them).
    reward_key = next(k for k in features if k.endswith("reward"))
    done_key = next(k for k in features if k.endswith("done"))
    ds = LeRobotDataset.create(
        repo_id="local/matt_bc_tiny", fps=10, features=features, root=root, use_videos=False
    )
    rng = np.random.default_rng(seed)
    for _ in range(n_episodes):
        pose = np.array([200.0, 200.0, 0.0])
        goal = rng.uniform(50, 350, size=2)
        for t in range(n_frames):
            delta = np.clip(goal - pose[:2], -10, 10).astype(np.float32)
            targets = np.tile([0.0, 0.0, 62500.0, 0.0, 62500.0], (K_SLOTS, 1)).astype(np.float32)
            targets[0] = [goal[0], goal[1], 0.25, 0.0, 0.25]
            mask = np.zeros(K_SLOTS, np.float32)
            mask[0] = 1.0
            ego = (rng.random((4, MAP_SIZE, MAP_SIZE)) > 0.8).astype(np.float32)
            ds.add_frame(
                {
                    OBS_STATE: pose.astype(np.float32),
                    OBS_TARGETS: targets,
                    OBS_TARGET_MASK: mask,
                    OBS_EGO_MAP: encode_ego_map(ego),
                    ACTION: delta / np.float32(10.0),  # env action: fraction of max_step (10 px)
                    reward_key: np.array([1.0], np.float32),
                    done_key: np.array([t == n_frames - 1]),
                    "task": "frontier exploration",
                }
            )
            pose = pose + np.array([delta[0], delta[1], 0.0])
            pose[2] = float(np.arctan2(delta[1], delta[0]))
        ds.save_episode()
    ds.finalize()
    return root


@pytest.fixture
def tiny_dataset(tmp_path: Path) -> Callable[..., Path]:
    def _make(name: str = "tiny", **kwargs: Any) -> Path:
        return write_tiny_dataset(tmp_path / name, **kwargs)

    return _make
