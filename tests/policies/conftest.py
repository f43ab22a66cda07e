"""Factories shared by the matt_diff and matt_bc tests: tiny configs, observation frames/windows, a dataset.

``tiny_config(policy_type, ...)`` builds either config with tiny encoders (model tests run in well under
a second each); the per-policy ``make_config`` fixtures in ``matt_diff/`` and ``matt_bc/`` are thin
wrappers over it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from lerobot.configs import FeatureType, PolicyFeature, PreTrainedConfig
from lerobot.utils.constants import ACTION, OBS_STATE

import lerobot_matt  # noqa: F401  (registers matt_diff / matt_bc / matt_tracking)
from lerobot_matt.dataset_builders.features import NEXT_DONE, NEXT_REWARD, dataset_features, encode_ego_map
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

from .tiny_policy import TINY_ENCODERS, random_window

K_SLOTS = 6
MAP_SIZE = 128
POLICY_TYPES = ("matt_diff", "matt_bc")

# Per policy type: the tiny sizes of the fields that are not shared encoder fields.
TINY: dict[str, dict[str, Any]] = {
    "matt_diff": {
        **TINY_ENCODERS,
        "down_dims": (16, 32),
        "diffusion_step_embed_dim": 16,
        "num_inference_steps": 3,
        # Plain sampling unless a test asks for it (tests/policies/matt_diff/test_safe_sampling.py).
        "safe_sampling": False,
    },
    "matt_bc": {**TINY_ENCODERS, "head_hidden_dims": (32,)},
}
# The env's dynamics under the reference preset, as a dataset's provenance records them (matt_diff).
SAFE_DYNAMICS = {
    "safe_max_step_px": 10.0,
    "safe_momentum": 0.5,
    "safe_footprint_px": 5.0,
    "safe_px_per_cell": 2.0,
}


def policy_features(
    n_slots: int = K_SLOTS, map_size: int = MAP_SIZE, drop: tuple[str, ...] = ()
) -> dict[str, PolicyFeature]:
    """The dataset's input features as a policy sees them, without the keys in ``drop``."""
    feats = {
        OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(3,)),
        OBS_TARGETS: PolicyFeature(type=FeatureType.STATE, shape=(n_slots, 5)),
        OBS_TARGET_MASK: PolicyFeature(type=FeatureType.STATE, shape=(n_slots,)),
        OBS_EGO_MAP: PolicyFeature(type=FeatureType.STATE, shape=(4, map_size, map_size)),
    }
    return {k: v for k, v in feats.items() if k not in drop}


def tiny_config(policy_type: str, tiny: bool = True, **overrides: Any) -> Any:
    """A ``policy_type`` config with the test features (tiny sizes unless ``tiny=False``)."""
    kwargs: dict[str, Any] = {
        "input_features": policy_features(),
        "output_features": {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(2,))},
        "device": "cpu",
        "push_to_hub": False,
    }
    if policy_type == "matt_diff":
        kwargs.update(SAFE_DYNAMICS)  # as a policy built from a dataset has them
    if tiny:
        kwargs.update(TINY[policy_type])
    kwargs.update(overrides)
    return PreTrainedConfig.get_choice_class(policy_type)(**kwargs)


def tiny_cli_flags(policy_type: str) -> list[str]:
    """``TINY[policy_type]`` as lerobot-train flags (safe sampling keeps its default)."""

    def text(value: Any) -> str:
        if isinstance(value, tuple):
            return "[" + ",".join(str(v) for v in value) + "]"
        return str(value).lower() if isinstance(value, bool) else str(value)

    return [f"--policy.{k}={text(v)}" for k, v in TINY[policy_type].items() if k != "safe_sampling"]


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


def make_frame_of(batch: int = 2, seed: int = 0, n_slots: int = K_SLOTS) -> dict[str, torch.Tensor]:
    return random_frame(torch.Generator().manual_seed(seed), batch, n_slots)


def make_window_of(config: Any, batch: int = 2, seed: int = 0) -> dict[str, torch.Tensor]:
    """Training-style batch: every observation key (B, T_o, ...), action (B, H, 2), action_is_pad (B, H)."""
    return random_window(random_frame, config.n_obs_steps, config.horizon, batch, seed)


def fixed_observation() -> dict[str, torch.Tensor]:
    """One seeded env observation (batch of 1) for driving a trained checkpoint."""
    g = torch.Generator().manual_seed(0)
    return {
        OBS_STATE: torch.tensor([[100.0, 80.0, 0.3]]),
        OBS_TARGETS: torch.rand(1, K_SLOTS, 5, generator=g) * 100,
        OBS_TARGET_MASK: torch.ones(1, K_SLOTS),
        OBS_EGO_MAP: torch.rand(1, 4, MAP_SIZE, MAP_SIZE, generator=g),
    }


def build_expert_dataset(root: Path, repo_id: str) -> Path:
    """A real 2-episode expert dataset (procedural map, frontier expert, 24 steps) from the builder."""
    from lerobot_matt.dataset_builders.builder import build_dataset
    from lerobot_matt.dataset_builders.config import BuildConfig

    config = BuildConfig(
        repo_id=repo_id, root=root, maps=("procedural",), experts=("frontier",), episodes=2, max_steps=24
    )
    build_dataset(config, progress=False)
    return root


@pytest.fixture
def make_policy_features() -> Callable[..., dict[str, PolicyFeature]]:
    return policy_features


@pytest.fixture
def make_frame() -> Callable[..., dict[str, torch.Tensor]]:
    return make_frame_of


@pytest.fixture
def make_window() -> Callable[..., dict[str, torch.Tensor]]:
    return make_window_of


def write_dataset(
    root: Path,
    repo_id: str = "local/matt_tiny",
    n_episodes: int = 2,
    n_frames: int = 16,
    seed: int = 0,
    drop: str | None = None,
) -> Path:
    """A LeRobotDataset v3 with the real features of dataset_builders (uint8 ego map codes).

    The agent heads for the first target (a learnable, non-constant expert) so that stats are sane;
    actions are env actions (fractions of the 10 px max_step, docs/env.md). ``drop`` leaves one
    feature out (for the bad-input tests).
    """
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    features = dataset_features(K_SLOTS)
    if drop is not None:
        features.pop(drop)
    ds = LeRobotDataset.create(repo_id=repo_id, fps=10, features=features, root=root, use_videos=False)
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
            frame = {
                OBS_STATE: pose.astype(np.float32),
                OBS_TARGETS: targets,
                OBS_TARGET_MASK: mask,
                OBS_EGO_MAP: encode_ego_map(ego),
                ACTION: delta / np.float32(10.0),  # env action: fraction of max_step (10 px)
                NEXT_REWARD: np.array([1.0], np.float32),
                NEXT_DONE: np.array([t == n_frames - 1]),
                "task": "frontier exploration",
            }
            ds.add_frame({k: v for k, v in frame.items() if k in features or k == "task"})
            pose = pose + np.array([delta[0], delta[1], 0.0])
            pose[2] = float(np.arctan2(delta[1], delta[0]))
        ds.save_episode()
    ds.finalize()
    return root


@pytest.fixture
def tiny_dataset(tmp_path: Path) -> Callable[..., Path]:
    """``tiny_dataset(name="tiny", **write_dataset kwargs)`` -> the root of a dataset under tmp_path."""

    def _make(name: str = "tiny", **kwargs: Any) -> Path:
        return write_dataset(tmp_path / name, **kwargs)

    return _make
