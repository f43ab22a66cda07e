"""Learned LeRobot policies (``matt_diff``, ``matt_diff_nomap``, ``bc``) as evaluation methods.

Loading follows LeRobot's own eval path: ``get_policy_class(cfg.type).from_pretrained`` after
``import lerobot_matt`` (which registers the plugin policies), ``make_pre_post_processors(cfg,
pretrained_path=...)``, and ``preprocess_observation`` to map the env observation to ``observation.*``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from lerobot_matt.evaluation.config import EvaluationInputError


@dataclass(frozen=True)
class ExpectedPolicy:
    """What a method name requires of a checkpoint's ``config.json``."""

    policy_type: str
    use_map_encoder: bool | None = None


EXPECTED: dict[str, ExpectedPolicy] = {
    "matt_diff": ExpectedPolicy("matt_diff", use_map_encoder=True),
    "matt_diff_safe": ExpectedPolicy("matt_diff", use_map_encoder=True),
    "matt_diff_nomap": ExpectedPolicy("matt_diff", use_map_encoder=False),
    "bc": ExpectedPolicy("matt_bc"),
}


def resolve_pretrained_dir(path: Path) -> Path:
    """Accept a ``pretrained_model`` dir, a ``checkpoints/<step>`` dir or a ``lerobot-train`` output dir."""
    for candidate in (path, path / "pretrained_model", path / "checkpoints" / "last" / "pretrained_model"):
        if (candidate / "config.json").is_file():
            return candidate
    raise EvaluationInputError(
        f"{path} is not a LeRobot policy checkpoint: no config.json in it, in pretrained_model/ or in "
        "checkpoints/last/pretrained_model/"
    )


def is_policy_checkpoint(path: Path) -> bool:
    """Whether ``path`` is (or holds) a LeRobot policy checkpoint, in ``resolve_pretrained_dir``'s sense."""
    try:
        resolve_pretrained_dir(path)
    except EvaluationInputError:
        return False
    return True


def policy_fingerprint(path: Path) -> dict[str, Any]:
    """What a LeRobot checkpoint's behaviour depends on, for ``results.json``'s meta: ``weights_sha256``
    (of the bytes of ``model.safetensors``) and ``config`` (its ``config.json`` as saved). A reader of the
    results (the model card of ``lerobot_matt.model_card``) checks them against the model it describes."""
    pretrained = resolve_pretrained_dir(path)
    weights = hashlib.sha256((pretrained / "model.safetensors").read_bytes()).hexdigest()
    config = json.loads((pretrained / "config.json").read_text(encoding="utf-8"))
    return {"weights_sha256": weights, "config": config}


def validate_policy_checkpoint(method: str, path: Path) -> Path:
    """Check (cheaply, without loading weights) that ``path`` holds a policy of the type ``method`` needs."""
    if method not in EXPECTED:
        raise EvaluationInputError(f"no policy type known for method {method!r}; known: {sorted(EXPECTED)}")
    expected = EXPECTED[method]
    pretrained = resolve_pretrained_dir(path)
    try:
        config = json.loads((pretrained / "config.json").read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise EvaluationInputError(
            f"checkpoint of {method!r}: cannot read {pretrained / 'config.json'}: {exc}"
        ) from exc
    found = config.get("type")
    if found != expected.policy_type:
        raise EvaluationInputError(
            f"checkpoint of {method!r} at {pretrained} holds a policy of type {found!r}, "
            f"expected {expected.policy_type!r}"
        )
    if expected.use_map_encoder is not None:
        use_map = bool(config.get("use_map_encoder", True))
        if use_map != expected.use_map_encoder:
            hint = "matt_diff_nomap" if not use_map else "matt_diff"
            raise EvaluationInputError(
                f"checkpoint of {method!r} at {pretrained} has use_map_encoder={use_map}; "
                f"evaluate it as {hint!r}"
            )
    missing = [n for n in ("model.safetensors", "policy_preprocessor.json") if not (pretrained / n).is_file()]
    if missing:
        raise EvaluationInputError(f"checkpoint of {method!r} at {pretrained} lacks {missing}")
    return pretrained


class LeRobotPolicyMethod:
    """A LeRobot policy driven exactly as ``lerobot-eval`` drives it, one env at a time.

    ``overrides`` set config fields before the policy is built (inference-time settings).
    ``reset(seed)`` clears the policy's queues and seeds torch, so a stochastic (diffusion) policy is
    reproducible per episode (the reference DP evaluation was not seeded).
    """

    def __init__(
        self, method: str, checkpoint: Path, device: str, overrides: dict[str, Any] | None = None
    ) -> None:
        import torch
        from lerobot.configs.policies import PreTrainedConfig
        from lerobot.policies.factory import get_policy_class, make_pre_post_processors

        import lerobot_matt  # noqa: F401  (registers the plugin policy types)

        self.method = method
        self.pretrained = validate_policy_checkpoint(method, checkpoint)
        cfg = PreTrainedConfig.from_pretrained(str(self.pretrained))
        cfg.device = device
        # Inference-time settings (e.g. safe_sampling), like lerobot-eval's --policy.<field> overrides.
        for key, value in (overrides or {}).items():
            if not hasattr(cfg, key):
                raise EvaluationInputError(f"checkpoint {self.pretrained}: its config has no field {key!r}")
            setattr(cfg, key, value)
        self.policy: Any = get_policy_class(cfg.type).from_pretrained(str(self.pretrained), config=cfg)
        self.policy.to(device)
        self.policy.eval()
        self.preprocessor, self.postprocessor = make_pre_post_processors(
            cfg,
            pretrained_path=str(self.pretrained),
            preprocessor_overrides={"device_processor": {"device": device}},
        )
        self._torch = torch

    @property
    def interventions(self) -> int | None:
        """Safe-sampling interventions since the last ``reset`` (None for a policy without them)."""
        counters = getattr(self.policy, "safety_counters", None)
        if counters is None or not getattr(self.policy.config, "safe_sampling", False):
            return None
        return counters.interventions - self._interventions_at_reset

    def reset(self, seed: int) -> None:
        counters = getattr(self.policy, "safety_counters", None)
        self._interventions_at_reset = counters.interventions if counters is not None else 0
        self._torch.manual_seed(seed)
        self.policy.reset()
        self.preprocessor.reset()
        self.postprocessor.reset()

    def act(self, obs: dict[str, np.ndarray], env: gym.Env) -> np.ndarray:
        from lerobot.envs.utils import preprocess_observation

        batch = {key: np.asarray(value)[None] for key, value in obs.items()}
        observation: dict[str, Any] = preprocess_observation(batch)
        base = env.unwrapped
        observation["task"] = [str(getattr(base, "task_description", getattr(base, "task", "")))]
        observation = self.preprocessor(observation)
        with self._torch.inference_mode():
            action = self.policy.select_action(observation)
        action = self.postprocessor(action)
        return np.asarray(action.to("cpu").numpy()[0], dtype=np.float32)
