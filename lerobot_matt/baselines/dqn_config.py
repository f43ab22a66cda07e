"""Configuration of the DQN baseline (training run + network + observation transform)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from lerobot_matt.envs.world import validation as check

_PRESETS = ("reference", "paper")
_COLLISION_MODES = ("block", "freeze", "terminate")


@dataclass(frozen=True)
class DqnConfig:
    """One DQN training run. Every field is validated at construction.

        Env: ``maps`` are map specs for ``load_map`` (``.png``/``.json`` paths or ``procedural[:SEED]``); one
        env per map runs in a ``DummyVecEnv`` (so the paper's four training maps train together).
        ``env_preset`` names an ``lerobot_matt.envs.presets`` preset; ``collision_mode`` overrides its
        ``AgentParams.collision_mode`` for training (``block`` by default: with the paper's reward, ending an
        episode at a wall can be *more* rewarding than continuing while detected targets drift, and a frozen
        robot yields only uninformative transitions). ``collision_penalty`` (>= 0, default 0 = the paper's
    reward unchanged) is subtracted on steps that hit a wall. ``max_episode_steps`` truncates episodes.
        Observation: ``ego_pool`` average-pools the ego map (see ``dqn_observation``).
        Network: ``map_embed_dim`` (CNN head width), ``target_dim`` / ``target_layers`` (matt_diff
        ``TargetEncoder``), ``net_arch`` (hidden layers of the Q head).
        SB3 DQN hyper-parameters keep their SB3 names; ``buffer_size`` bounds memory at about
    ``2 * buffer_size * (4 * (128 / ego_pool)^2 + 180)`` bytes (16.5 KiB per observation at ego_pool=2).
    """

    maps: tuple[str, ...]
    timesteps: int
    seed: int = 0
    env_preset: str = "reference"
    collision_mode: str = "block"
    collision_penalty: float = 0.0
    max_episode_steps: int = 500
    ego_pool: int = 2
    map_embed_dim: int = 256
    target_dim: int = 128
    target_layers: int = 1
    net_arch: tuple[int, ...] = (256, 256)
    learning_rate: float = 1e-4
    buffer_size: int = 20_000
    learning_starts: int = 1_000
    batch_size: int = 32
    gamma: float = 0.99
    train_freq: int = 4
    gradient_steps: int = 1
    target_update_interval: int = 2_000
    exploration_fraction: float = 0.3
    exploration_initial_eps: float = 1.0
    exploration_final_eps: float = 0.05
    max_grad_norm: float = 10.0

    def __post_init__(self) -> None:
        if not self.maps or not all(isinstance(m, str) and m for m in self.maps):
            raise ValueError(f"DqnConfig.maps must be a non-empty tuple of map specs, got {self.maps!r}")
        check.each_field(
            self,
            check.positive_int,
            "timesteps",
            "max_episode_steps",
            "ego_pool",
            "map_embed_dim",
            "target_dim",
            "target_layers",
            "buffer_size",
            "batch_size",
            "train_freq",
            "gradient_steps",
            "target_update_interval",
        )
        check.int_at_least("DqnConfig", "learning_starts", self.learning_starts, 0)
        check.one_of("DqnConfig", "env_preset", self.env_preset, _PRESETS)
        check.one_of("DqnConfig", "collision_mode", self.collision_mode, _COLLISION_MODES)
        if not self.net_arch:
            raise ValueError(f"DqnConfig.net_arch must hold at least one layer, got {self.net_arch!r}")
        for hidden in self.net_arch:
            check.positive_int("DqnConfig", "net_arch", hidden)
        if self.target_dim % 4 != 0:
            raise ValueError(
                f"DqnConfig.target_dim must be divisible by 4 (attention heads), got {self.target_dim}"
            )
        check.non_negative("DqnConfig", "collision_penalty", self.collision_penalty)
        check.each_field(self, check.positive, "learning_rate", "max_grad_norm")
        check.each_field(
            self,
            check.probability,
            "gamma",
            "exploration_fraction",
            "exploration_initial_eps",
            "exploration_final_eps",
        )

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DqnConfig:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"DqnConfig got unknown fields {unknown}")
        values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        return cls(**values)
