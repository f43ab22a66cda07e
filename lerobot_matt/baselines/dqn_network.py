"""The DQN's Q-network: its SB3 policy arguments (one definition for training and loading) and reading it
back from ``model.zip`` without unpickling anything.

SB3's ``DQN.load`` runs ``cloudpickle.loads`` on every ``":serialized:"`` entry of the zip's ``data``
JSON (policy class, spaces, schedules, ...), so a crafted ``model.zip`` executes code on load. Here the
policy is rebuilt from this package's classes and the checkpoint's ``DqnConfig`` instead: ``data`` is
parsed as plain JSON, its serialized entries are never decoded (a few plain numbers are compared with
the config, to catch a ``model.zip`` from another run), and ``policy.pth`` is read with
``torch.load(..., weights_only=True)`` and loaded strictly (every key and shape must match).
"""

from __future__ import annotations

import io
import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.dqn.policies import MultiInputPolicy

from lerobot_matt.baselines.discrete_actions import ACTION_TABLE
from lerobot_matt.baselines.dqn_config import DqnConfig
from lerobot_matt.baselines.dqn_observation import dqn_observation_space
from lerobot_matt.baselines.features_extractor import TrackingFeaturesExtractor
from lerobot_matt.envs.presets import make_params
from lerobot_matt.envs.world.ego_map import N_CHANNELS
from lerobot_matt.policies.matt_diff.encoders import TargetEncoderConfig

POLICY_WEIGHTS = "policy.pth"
DATA = "data"
# Plain (JSON) hyper-parameters SB3 writes to ``data`` that must equal the checkpoint's DqnConfig.
_CHECKED_DATA = ("seed", "gamma", "batch_size", "learning_starts", "target_update_interval", "learning_rate")


def policy_kwargs(config: DqnConfig) -> dict[str, Any]:
    """SB3 ``policy_kwargs`` of the DQN's ``MultiInputPolicy`` (features extractor + Q head)."""
    return {
        "features_extractor_class": TrackingFeaturesExtractor,
        "features_extractor_kwargs": {
            "map_embed_dim": config.map_embed_dim,
            "target_encoder": TargetEncoderConfig(
                dim=config.target_dim,
                n_layers=config.target_layers,
                ff_dim=2 * config.target_dim,
                dropout=0.0,
            ),
        },
        "net_arch": list(config.net_arch),
    }


def observation_space(config: DqnConfig) -> spaces.Dict:
    """The DQN observation space of the training env (preset ``config.env_preset``), without building one.

    Only the shapes matter: ``dqn_observation_space`` keeps them and replaces every bound.
    """
    params = make_params(config.env_preset)
    k, side = params.n_slots, params.ego.size
    unbounded = {
        "agent_pos": (3,),
        "targets": (k, 5),
        "target_mask": (k,),
        "ego_map": (N_CHANNELS, side, side),
    }
    env_space = spaces.Dict(
        {key: spaces.Box(-np.inf, np.inf, shape, np.float32) for key, shape in unbounded.items()}
    )
    return dqn_observation_space(env_space, config.ego_pool)


def build_policy(config: DqnConfig, device: str = "cpu") -> MultiInputPolicy:
    """A fresh (untrained) Q policy with the architecture of ``config``, in eval mode on ``device``."""
    policy = MultiInputPolicy(
        observation_space(config),
        spaces.Discrete(len(ACTION_TABLE)),
        lambda _: config.learning_rate,  # builds the optimizer only; inference never steps it
        **policy_kwargs(config),
    )
    policy.set_training_mode(False)
    return policy.to(device)


def _check_data(path: Path, raw: bytes, config: DqnConfig) -> None:
    try:
        data = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: its {DATA!r} entry is not JSON: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(f"{path}: its {DATA!r} entry is a {type(data).__name__}, expected an object")
    expected = {**{name: getattr(config, name) for name in _CHECKED_DATA}, "n_envs": len(config.maps)}
    wrong = {k: (data.get(k), v) for k, v in expected.items() if data.get(k) != v}
    if wrong:
        text = ", ".join(f"{k}={got!r} (config {want!r})" for k, (got, want) in wrong.items())
        raise ValueError(f"{path} was not written with this checkpoint's dqn_checkpoint.json: {text}")


def load_policy(model_path: Path, config: DqnConfig, device: str = "cpu") -> MultiInputPolicy:
    """The trained Q policy of an SB3 ``model.zip``; raises ValueError naming the file when it is not a
    readable DQN zip, disagrees with ``config``, or its weights do not fit the architecture."""
    try:
        with zipfile.ZipFile(model_path) as archive:
            names = set(archive.namelist())
            missing = [n for n in (DATA, POLICY_WEIGHTS) if n not in names]
            if missing:
                raise ValueError(f"{model_path} lacks {missing}: not a stable-baselines3 model zip")
            data, weights = archive.read(DATA), archive.read(POLICY_WEIGHTS)
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise ValueError(f"{model_path} is not a readable zip ({exc}); copy it again or retrain") from exc
    _check_data(model_path, data, config)
    try:
        state = torch.load(io.BytesIO(weights), map_location=device, weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError) as exc:
        raise ValueError(f"{model_path}: {POLICY_WEIGHTS} is not a plain tensor state dict: {exc}") from exc
    policy = build_policy(config, device)
    try:
        policy.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise ValueError(
            f"{model_path}: {POLICY_WEIGHTS} does not fit the network of its dqn_checkpoint.json: {exc}"
        ) from exc
    return policy
