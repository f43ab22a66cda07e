"""DAgger data: a trained policy drives, the episode's expert labels every state it reaches.

Recovery noise (``perturbation.py``) shows states *near* the experts' paths. A trained policy drifts
into its own states (it hugs walls, circles in rooms it has seen), and a diffusion policy that has never
seen those states repeats the drift. One DAgger round (Ross et al., AISTATS 2011) rolls the policy out
and records, at each state it visits, the expert's action for that state; training on the union of the
expert data and these frames teaches the policy what to do where it actually goes.

The policy runs exactly as ``lerobot-eval`` runs it (``LeRobotPolicyMethod``: its own queues, torch
seeded per episode) with safe sampling off, so the states are those of the plain policy. With
probability ``expert_mix`` per step the expert's own action is executed instead (DAgger's beta); the
draw comes from a Generator derived from the episode seed, so a build stays deterministic given the
checkpoint.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from lerobot_matt.envs.world import validation as check

# Salt of the expert-mix Generator (differs from the perturbation's, so the two streams never coincide).
_SALT = 0xDA66


@dataclass(frozen=True)
class DaggerConfig:
    """The policy that drives a DAgger build (off by default: the experts drive).

    Attributes:
        policy: a ``pretrained_model`` folder (or a checkpoint folder holding one) of a ``matt_diff`` or
            ``matt_bc`` policy; None = no DAgger.
        expert_mix: probability per step that the expert's action is executed instead of the policy's
            (DAgger's beta), in [0, 1).
    """

    policy: str | None = None
    expert_mix: float = 0.0

    def __post_init__(self) -> None:
        if self.policy is not None and (not isinstance(self.policy, str) or not self.policy):
            raise ValueError(f"DaggerConfig.policy must be a checkpoint path or None, got {self.policy!r}")
        value = self.expert_mix
        check.in_range("DaggerConfig", "expert_mix", value, 0.0, 1.0, high_open=True)
        if self.policy is None and value != 0.0:
            raise ValueError(f"DaggerConfig.expert_mix={value!r} needs DaggerConfig.policy")
        if self.policy is not None:
            policy_method(Path(self.policy))  # fail at construction, not in a worker

    @property
    def active(self) -> bool:
        return self.policy is not None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def policy_method(checkpoint: Path) -> str:
    """The evaluation method name that loads ``checkpoint`` (``matt_diff`` or ``bc``); ValueError when the
    folder holds no policy checkpoint of either type."""
    import json

    from lerobot_matt.evaluation.config import EvaluationInputError
    from lerobot_matt.evaluation.learned import resolve_pretrained_dir

    try:
        pretrained = resolve_pretrained_dir(checkpoint)
    except EvaluationInputError as exc:
        raise ValueError(f"DaggerConfig.policy: {exc}") from None
    kind = json.loads((pretrained / "config.json").read_text(encoding="utf-8")).get("type")
    methods = {"matt_diff": "matt_diff", "matt_bc": "bc"}
    if kind not in methods:
        raise ValueError(f"DaggerConfig.policy: {pretrained} holds a {kind!r} policy, not matt_diff/matt_bc")
    return methods[kind]


def model_digest(checkpoint: Path) -> str:
    """sha256 of the driving policy's weights (episode provenance: which policy visited the states)."""
    weights = Path(checkpoint) / "model.safetensors"
    return hashlib.sha256(weights.read_bytes()).hexdigest()


class PolicyDriver:
    """The executed actions of a DAgger episode (one instance per worker process; loads the policy once)."""

    def __init__(self, config: DaggerConfig) -> None:
        import torch

        from lerobot_matt.evaluation.learned import LeRobotPolicyMethod

        if config.policy is None:
            raise ValueError("PolicyDriver needs DaggerConfig.policy")
        torch.set_num_threads(1)  # one worker process = one core
        self.config = config
        # Plain policy: the states to label are where the policy goes without a safety layer.
        path = Path(config.policy)
        method = policy_method(path)
        overrides = {"safe_sampling": False} if method == "matt_diff" else {}
        self._method = LeRobotPolicyMethod(method, path, "cpu", overrides)
        self.digest = model_digest(self._method.pretrained)
        self._rng = np.random.default_rng(0)
        self.policy_steps = 0

    def reset(self, episode_seed: int) -> None:
        self._method.reset(int(episode_seed))
        self._rng = np.random.default_rng([int(episode_seed) % 2**63, _SALT])
        self.policy_steps = 0

    def act(self, obs: dict[str, np.ndarray], env: gym.Env, expert_action: np.ndarray) -> np.ndarray:
        """The action to execute; the policy is queried every step so its action queue stays in step."""
        action = self._method.act(obs, env)
        if self._rng.random() < self.config.expert_mix:
            return np.asarray(expert_action, dtype=np.float32)
        self.policy_steps += 1
        return np.asarray(action, dtype=np.float32)

    def provenance(self) -> dict[str, Any]:
        return {
            "policy": str(self._method.pretrained),
            "policy_sha256": self.digest,
            "expert_mix": self.config.expert_mix,
            "policy_steps": self.policy_steps,
        }
