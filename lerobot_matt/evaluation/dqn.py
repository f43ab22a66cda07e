"""The DQN baseline (``lerobot-matt train-dqn`` checkpoint) as an evaluation method.

Loading and the greedy policy live in ``lerobot_matt.baselines.dqn_checkpoint``; this is the adapter.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

from lerobot_matt.evaluation.config import EvaluationInputError


def validate_dqn_checkpoint(path: Path) -> None:
    """Cheap check (no weights loaded): a DQN checkpoint dir (or its model.zip) with matching metadata."""
    from lerobot_matt.baselines.dqn_checkpoint import read_checkpoint

    try:
        read_checkpoint(path)
    except (OSError, ValueError) as exc:
        raise EvaluationInputError(f"checkpoint of 'dqn': {exc}") from exc


class DqnMethod:
    """Greedy (argmax Q) DQN; stateless, so ``reset`` only forwards to the policy."""

    def __init__(self, checkpoint: Path, device: str) -> None:
        from lerobot_matt.baselines.dqn_checkpoint import load_dqn_policy

        self.policy = load_dqn_policy(checkpoint, device=device)

    def reset(self, seed: int) -> None:
        del seed
        self.policy.reset()

    def act(self, obs: dict[str, np.ndarray], env: gym.Env) -> np.ndarray:
        del env
        return np.asarray(self.policy.act(obs), dtype=np.float32)
