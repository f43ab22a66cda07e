"""Factories for the MATT-Diff tests: configs, observation frames/windows, and a synthetic dataset."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_STATE

import lerobot_matt  # noqa: F401  (registers matt_diff / matt_tracking)
from lerobot_matt.dataset_builders.features import NEXT_DONE, NEXT_REWARD, dataset_features, encode_ego_map
from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

from ..tiny_policy import TINY_ENCODERS, random_window

K_SLOTS = 6
MAP_SIZE = 128

TINY = {
    **TINY_ENCODERS,
    "down_dims": (16, 32),
    "diffusion_step_embed_dim": 16,
    "num_inference_steps": 3,
    # Plain sampling unless a test asks for it (tests/policies/matt_diff/test_safe_sampling.py).
    "safe_sampling": False,
}
# The env's dynamics under the reference preset, as a dataset's provenance records them.
SAFE_DYNAMICS = {
    "safe_max_step_px": 10.0,
    "safe_momentum": 0.5,
    "safe_footprint_px": 5.0,
    "safe_px_per_cell": 2.0,
}


def policy_features(n_slots: int = K_SLOTS, map_size: int = MAP_SIZE) -> dict[str, PolicyFeature]:
    return {
        OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(3,)),
        OBS_TARGETS: PolicyFeature(type=FeatureType.STATE, shape=(n_slots, 5)),
        OBS_TARGET_MASK: PolicyFeature(type=FeatureType.STATE, shape=(n_slots,)),
        OBS_EGO_MAP: PolicyFeature(type=FeatureType.STATE, shape=(4, map_size, map_size)),
    }


@pytest.fixture
def make_policy_features() -> Callable[..., dict[str, PolicyFeature]]:
    return policy_features


@pytest.fixture
def make_config() -> Callable[..., MattDiffConfig]:
    def _make(tiny: bool = True, **overrides: Any) -> MattDiffConfig:
        kwargs: dict[str, Any] = {
            "input_features": policy_features(),
            "output_features": {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(2,))},
            "device": "cpu",
            "push_to_hub": False,
            **SAFE_DYNAMICS,  # as a policy built from a dataset has them
        }
        if tiny:
            kwargs.update(TINY)
        kwargs.update(overrides)
        return MattDiffConfig(**kwargs)

    return _make


def random_frame(gen: torch.Generator, batch: int, n_slots: int = K_SLOTS) -> dict[str, torch.Tensor]:
    """One observation per sample (world frame).

    state (B, 3), targets (B, K, 5), mask (B, K), ego_map (B, 4, S, S)."""
    pos = torch.rand(batch, 2, generator=gen) * 400
    theta = (torch.rand(batch, 1, generator=gen) * 2 - 1) * torch.pi
    mu = torch.rand(batch, n_slots, 2, generator=gen) * 400
    sig = 5 + torch.rand(batch, n_slots, 2, generator=gen) * 60
    rho = (torch.rand(batch, n_slots, generator=gen) * 2 - 1) * 0.5
    sxy = rho * sig[..., 0] * sig[..., 1]
    targets = torch.cat([mu, sig[..., :1] ** 2, sxy[..., None], sig[..., 1:] ** 2], dim=-1)
    mask = (torch.rand(batch, n_slots, generator=gen) > 0.4).float()
    ego = (torch.rand(batch, 4, MAP_SIZE, MAP_SIZE, generator=gen) > 0.7).float()
    return {
        OBS_STATE: torch.cat([pos, theta], dim=-1),
        OBS_TARGETS: targets,
        OBS_TARGET_MASK: mask,
        OBS_EGO_MAP: ego,
    }


@pytest.fixture
def make_frame() -> Callable[..., dict[str, torch.Tensor]]:
    def _make(batch: int = 2, seed: int = 0, n_slots: int = K_SLOTS) -> dict[str, torch.Tensor]:
        return random_frame(torch.Generator().manual_seed(seed), batch, n_slots)

    return _make


@pytest.fixture
def make_window() -> Callable[..., dict[str, torch.Tensor]]:
    """Training-style batch: every observation key (B, T_o, ...), action (B, H, 2), action_is_pad."""

    def _make(config: MattDiffConfig, batch: int = 2, seed: int = 0) -> dict[str, torch.Tensor]:
        return random_window(random_frame, config.n_obs_steps, config.horizon, batch, seed)

    return _make


def write_synthetic_dataset(
    root: Path, n_episodes: int = 2, n_frames: int = 24, seed: int = 0, drop: str | None = None
) -> Path:
    """Writes a LeRobotDataset v3 with the builder's features (random but well-formed values).

    ``drop`` leaves one feature out (for the bad-input tests).
    """
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    features = dataset_features(K_SLOTS)
    if drop is not None:
        features.pop(drop)
    ds = LeRobotDataset.create(
        repo_id="local/matt_synthetic", fps=10, features=features, root=root, use_videos=False
    )
    rng = np.random.default_rng(seed)
    for _ in range(n_episodes):
        pose = np.array([200.0, 200.0, 0.0])
        for t in range(n_frames):
            action = rng.uniform(-10, 10, size=2).astype(np.float32)
            frame = {
                OBS_STATE: pose.astype(np.float32),
                OBS_TARGETS: np.concatenate(
                    [rng.uniform(0, 400, (K_SLOTS, 2)), np.tile([100.0, 0.0, 100.0], (K_SLOTS, 1))], axis=1
                ).astype(np.float32),
                OBS_TARGET_MASK: (rng.random(K_SLOTS) > 0.5).astype(np.float32),
                OBS_EGO_MAP: encode_ego_map((rng.random((4, MAP_SIZE, MAP_SIZE)) > 0.8).astype(np.float32)),
                ACTION: action,
                NEXT_REWARD: np.array([-1.0], dtype=np.float32),
                NEXT_DONE: np.array([t == n_frames - 1]),
                "task": "frontier exploration",
            }
            frame = {k: v for k, v in frame.items() if k in features or k == "task"}
            ds.add_frame(frame)
            pose = pose + np.array([action[0], action[1], 0.0])
            pose[2] = np.arctan2(action[1], action[0])
        ds.save_episode()
    ds.finalize()
    return root


@pytest.fixture
def synthetic_dataset(tmp_path: Path) -> Callable[..., Path]:
    def _make(name: str = "synthetic", **kwargs: Any) -> Path:
        return write_synthetic_dataset(tmp_path / name, **kwargs)

    return _make
