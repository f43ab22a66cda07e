"""DQN checkpoint layout, loading, and the deterministic policy the evaluator drives.

A checkpoint is a directory::

    DIR/model.zip             stable-baselines3 ``DQN.save`` (weights, policy kwargs, hyper-parameters);
                              loaded by ``dqn_network.load_policy``, which never unpickles it
    DIR/dqn_checkpoint.json   {"type": "dqn", "format_version", "action_table" (px), "max_step_px",
                               "config", "training"}

``load_dqn_policy(DIR or DIR/model.zip)`` returns a :class:`DqnPolicy` whose ``act(obs)`` maps one raw
env observation to a ``(2,) float32`` env action (fraction of max_step, docs/env.md), greedily
(argmax Q, no exploration); its
``reset(seed)`` / ``act(obs, env)`` also satisfy ``lerobot_matt.evaluation.method_protocol.Method``.
``read_checkpoint(path)`` validates a checkpoint without loading torch or SB3 (for early input checks).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_matt.baselines.discrete_actions import ACTION_TABLE, discrete_to_env_action, env_max_step_px
from lerobot_matt.baselines.dqn_config import DqnConfig
from lerobot_matt.baselines.dqn_observation import dqn_observation

CHECKPOINT_TYPE = "dqn"
# 2: env actions are fractions of max_step (Box(-1, 1)); max_step_px is recorded.
FORMAT_VERSION = 2
MODEL_FILE = "model.zip"
META_FILE = "dqn_checkpoint.json"


@dataclass(frozen=True)
class DqnCheckpoint:
    """A validated checkpoint on disk (nothing heavy loaded yet)."""

    directory: Path
    config: DqnConfig
    max_step_px: float
    training: dict[str, Any]

    @property
    def model_path(self) -> Path:
        return self.directory / MODEL_FILE


def write_metadata(directory: Path, config: DqnConfig, max_step_px: float, training: dict[str, Any]) -> Path:
    path = directory / META_FILE
    payload = {
        "type": CHECKPOINT_TYPE,
        "format_version": FORMAT_VERSION,
        "action_table": ACTION_TABLE.tolist(),
        "max_step_px": float(max_step_px),
        "config": config.to_dict(),
        "training": training,
    }
    path.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
    return path


def read_checkpoint(path: str | Path) -> DqnCheckpoint:
    """Validate a checkpoint directory (or its ``model.zip``) cheaply; raises naming the culprit.

    ``FileNotFoundError`` for a missing path or file, ``ValueError`` for a checkpoint of another kind
    (e.g. a LeRobot ``pretrained_model`` directory) or an incompatible one.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"DQN checkpoint {p} does not exist")
    directory = p.parent if p.is_file() else p
    meta_path = directory / META_FILE
    if not meta_path.is_file():
        hint = " (it looks like a LeRobot policy checkpoint)" if (directory / "config.json").is_file() else ""
        raise ValueError(f"{directory} is not a DQN checkpoint: no {META_FILE} in it{hint}")
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"cannot read DQN checkpoint metadata {meta_path}: {exc}") from exc
    if meta.get("type") != CHECKPOINT_TYPE:
        raise ValueError(f"{meta_path} describes a checkpoint of type {meta.get('type')!r}, expected 'dqn'")
    if meta.get("format_version") != FORMAT_VERSION:
        raise ValueError(
            f"{meta_path} has format_version {meta.get('format_version')!r}; this code reads {FORMAT_VERSION}"
        )
    if not np.array_equal(np.asarray(meta.get("action_table"), dtype=np.float32), ACTION_TABLE):
        raise ValueError(f"{meta_path}: the saved action table differs from this code's ACTION_TABLE")
    if not (directory / MODEL_FILE).is_file():
        raise FileNotFoundError(f"DQN checkpoint {directory} lacks {MODEL_FILE}")
    max_step = meta.get("max_step_px")
    if not isinstance(max_step, int | float) or max_step <= 0:
        raise ValueError(f"{meta_path}: max_step_px must be a positive number, got {max_step!r}")
    return DqnCheckpoint(
        directory, DqnConfig.from_dict(meta["config"]), float(max_step), dict(meta.get("training", {}))
    )


class DqnPolicy:
    """A trained DQN as a deterministic controller over raw env observations.

    ``model`` is the SB3 Q policy (``stable_baselines3.dqn.policies.MultiInputPolicy``); its greedy
    ``predict`` is what ``DQN.predict(..., deterministic=True)`` returns.
    """

    name = "dqn"

    def __init__(self, model: Any, checkpoint: DqnCheckpoint) -> None:
        self.model = model
        self.checkpoint = checkpoint
        self.ego_pool = checkpoint.config.ego_pool

    def reset(self, seed: int | None = None) -> None:
        """No state to clear (no history, greedy actions); matches the evaluator's ``Method.reset``."""
        del seed

    def action_index(self, obs: dict[str, np.ndarray]) -> int:
        index, _ = self.model.predict(dqn_observation(obs, self.ego_pool), deterministic=True)
        return int(np.asarray(index).item())

    def act(self, obs: dict[str, np.ndarray], env: Any = None) -> np.ndarray:
        """(2,) float32 env action of the greedy action for one raw env observation.

        The px table is scaled by ``env``'s ``max_step`` when given (the evaluator's ``Method.act``),
        else by the training env's, recorded in the checkpoint (10 px in both presets).
        """
        max_step = env_max_step_px(env) if env is not None else self.checkpoint.max_step_px
        return discrete_to_env_action(self.action_index(obs), max_step)


def load_dqn_policy(path: str | Path, device: str = "cpu") -> DqnPolicy:
    """Load ``DIR`` (or ``DIR/model.zip``) written by ``lerobot-matt train-dqn``.

    Not ``DQN.load``, which unpickles the zip's serialized entries (code execution from a crafted file):
    the Q policy is rebuilt from ``dqn_checkpoint.json``'s config and only its tensors are read
    (``lerobot_matt.baselines.dqn_network``). ValueError naming the file when ``model.zip`` does not fit.
    """
    from lerobot_matt.baselines.dqn_network import load_policy

    checkpoint = read_checkpoint(path)
    return DqnPolicy(load_policy(checkpoint.model_path, checkpoint.config, device), checkpoint)
