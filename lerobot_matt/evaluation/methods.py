"""Method adapters and their registry.

Every evaluated method is a ``Method`` (``method_protocol.py``): ``reset(seed)`` at the start of an
episode (after ``env.reset``) and ``act(obs, env) -> (2,) float32 action`` each step. A ``MethodKind``
says how to check a spec in the main process (before any episode runs, so bad input fails early and
names the culprit) and how to build the adapter inside a worker. Plug a new kind in with
``register_method_kind``; the built-in kinds are registered at the bottom of this module and import
their heavy dependencies only when built.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from lerobot_matt.evaluation.config import EvaluationInputError, MethodSpec
from lerobot_matt.evaluation.method_protocol import Method
from lerobot_matt.evaluation.safety import SafetyShield


@dataclass(frozen=True)
class MethodKind:
    """A registered kind of method.

    Attributes:
        name: the ``--methods`` name.
        needs_checkpoint: True for learned methods (``name=CKPT``), False for the others (no ``=``).
        build: ``(spec, device) -> Method``, called in the worker process.
        validate: ``spec -> None``, called in the main process; raises ``EvaluationInputError``.
        prior_only: the row reports the Kalman prior with no detection at all (``never_detect``).
        description: one line for ``--help`` and the docs.
    """

    name: str
    needs_checkpoint: bool
    build: Callable[[MethodSpec, str], Method]
    validate: Callable[[MethodSpec], None] | None = None
    prior_only: bool = False
    description: str = ""


_REGISTRY: dict[str, MethodKind] = {}


def register_method_kind(kind: MethodKind, *, replace: bool = False) -> None:
    """Add a method kind (``replace=True`` to override a built-in one).

    With ``--workers > 1`` a kind registered at run time is pickled to the worker processes, so its
    ``build`` / ``validate`` must be importable top-level functions (not lambdas or closures).
    """
    if kind.name in _REGISTRY and not replace:
        raise ValueError(f"method kind {kind.name!r} is already registered")
    _REGISTRY[kind.name] = kind


def method_kinds() -> dict[str, MethodKind]:
    """The registered kinds by name (a copy)."""
    return dict(_REGISTRY)


def get_method_kind(name: str) -> MethodKind:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise EvaluationInputError(f"unknown method {name!r}; known methods: {sorted(_REGISTRY)}") from None


def validate_spec(spec: MethodSpec) -> MethodKind:
    """Check one spec without running anything heavy; returns its kind."""
    kind = get_method_kind(spec.kind)
    if kind.needs_checkpoint and spec.checkpoint is None:
        raise EvaluationInputError(f"method {spec.kind!r} needs a checkpoint: write {spec.kind}=PATH")
    if not kind.needs_checkpoint and spec.checkpoint is not None:
        raise EvaluationInputError(
            f"method {spec.kind!r} takes no checkpoint, got {spec.kind}={spec.checkpoint}"
        )
    if kind.needs_checkpoint and spec.checkpoint is not None and not spec.checkpoint.exists():
        raise EvaluationInputError(f"checkpoint of method {spec.kind!r} does not exist: {spec.checkpoint}")
    if kind.validate is not None:
        kind.validate(spec)
    return kind


class StationaryMethod:
    """Never moves: the zero displacement every step (the reference's 'robot never moves' row)."""

    def reset(self, seed: int) -> None:
        del seed

    def act(self, obs: dict[str, np.ndarray], env: gym.Env) -> np.ndarray:
        del obs, env
        return np.zeros(2, dtype=np.float32)


class ExpertMethod:
    """One of the expert planners of ``dataset_builders.experts``; it sees only the ``ExpertView``
    (agent-side state and beliefs, never the true targets). Its RNG is seeded from the episode seed."""

    def __init__(self, name: str) -> None:
        from lerobot_matt.dataset_builders.experts import make_expert

        self.name = name
        self._expert = make_expert(name)
        self._pending_seed: int | None = None

    def reset(self, seed: int) -> None:
        # The expert needs the env's map and parameters, which it gets at the first act().
        self._pending_seed = seed

    def act(self, obs: dict[str, np.ndarray], env: gym.Env) -> np.ndarray:
        from lerobot_matt.dataset_builders.experts import ExpertView

        base: Any = env.unwrapped
        if self._pending_seed is not None:
            self._expert.reset(base.occupancy, base.params, np.random.default_rng(self._pending_seed))
            self._pending_seed = None
        return np.asarray(self._expert.act(ExpertView.from_world_state(base.world_state)), dtype=np.float32)


def _build_stationary(spec: MethodSpec, device: str) -> Method:
    del spec, device
    return StationaryMethod()


def _expert_kind(name: str, description: str) -> MethodKind:
    def build(spec: MethodSpec, device: str) -> Method:
        del spec, device
        return ExpertMethod(name)

    return MethodKind(name=name, needs_checkpoint=False, build=build, description=description)


def _learned_kind(name: str, description: str, overrides: dict[str, Any] | None = None) -> MethodKind:
    def build(spec: MethodSpec, device: str) -> Method:
        from lerobot_matt.evaluation.learned import LeRobotPolicyMethod

        assert spec.checkpoint is not None
        return LeRobotPolicyMethod(name, spec.checkpoint, device, overrides=overrides)

    def validate(spec: MethodSpec) -> None:
        from lerobot_matt.evaluation.learned import validate_policy_checkpoint

        assert spec.checkpoint is not None
        validate_policy_checkpoint(name, spec.checkpoint)

    return MethodKind(
        name=name, needs_checkpoint=True, build=build, validate=validate, description=description
    )


def _shielded_kind(
    name: str, base: str, description: str, overrides: dict[str, Any] | None = None
) -> MethodKind:
    learned = _learned_kind(base, description, overrides)

    def build(spec: MethodSpec, device: str) -> Method:
        return SafetyShield(learned.build(spec, device))

    return MethodKind(
        name=name, needs_checkpoint=True, build=build, validate=learned.validate, description=description
    )


def _build_dqn(spec: MethodSpec, device: str) -> Method:
    from lerobot_matt.evaluation.dqn import DqnMethod

    assert spec.checkpoint is not None
    return DqnMethod(spec.checkpoint, device)


def _validate_dqn(spec: MethodSpec) -> None:
    from lerobot_matt.evaluation.dqn import validate_dqn_checkpoint

    assert spec.checkpoint is not None
    validate_dqn_checkpoint(spec.checkpoint)


for _kind in (
    # matt_diff is the plain policy (no safe sampling, whatever the checkpoint's default); matt_diff_safe
    # is the same checkpoint with its own safe sampling (observation only, like lerobot-eval gets it).
    _learned_kind(
        "matt_diff",
        "MATT-Diff policy checkpoint (policy type matt_diff), plain sampling",
        {"safe_sampling": False},
    ),
    _learned_kind(
        "matt_diff_safe",
        "the matt_diff checkpoint with safe sampling (--policy.safe_sampling, the observation alone)",
        {"safe_sampling": True},
    ),
    _learned_kind(
        "matt_diff_nomap",
        "MATT-Diff w/o map encoder (policy type matt_diff, use_map_encoder=false)",
        {"safe_sampling": False},  # safe sampling needs the ego map
    ),
    _learned_kind("bc", "behaviour cloning baseline (policy type matt_bc)"),
    _shielded_kind(
        "matt_diff_shield",
        "matt_diff",
        "plain matt_diff behind the privileged collision shield (reads the true map; evaluation/safety.py)",
        {"safe_sampling": False},
    ),
    _shielded_kind(
        "bc_shield",
        "bc",
        "bc behind the privileged collision shield (reads the true map; evaluation/safety.py)",
    ),
    MethodKind(
        name="dqn",
        needs_checkpoint=True,
        build=_build_dqn,
        validate=_validate_dqn,
        description="DQN checkpoint dir (or its model.zip) written by lerobot-matt train-dqn",
    ),
    _expert_kind("frontier", "frontier-based exploration expert"),
    _expert_kind("uncertainty", "uncertainty-based hybrid expert"),
    _expert_kind("time", "time-based hybrid expert"),
    MethodKind(name="stationary", needs_checkpoint=False, build=_build_stationary, description="never moves"),
    MethodKind(
        name="never_detect",
        needs_checkpoint=False,
        build=_build_stationary,
        prior_only=True,
        description="reference row: never moves and never detects (the Kalman prior only)",
    ),
):
    register_method_kind(_kind)

BUILTIN_KINDS: frozenset[str] = frozenset(_REGISTRY)
