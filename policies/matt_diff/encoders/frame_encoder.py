"""Per-frame fusion: c_t = LayerNorm(Linear([z_map_t, z_target_t])), the conditioning of one observation
step. Without the map encoder (the paper's ablation) c_t comes from the target embedding alone.

Shapes: ``N`` frames, ``K`` slots, ``D = cond_dim``.
``FrameEncoder(cfg)(ego_map (N, 4, S, S) | None, targets (N, K, 5), mask (N, K), pose (N, 3)) -> (N, D)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch import Tensor, nn

from lerobot_matt.envs.world import validation as check
from lerobot_matt.policies.matt_diff.encoders.map_encoder import MapEncoder, MapEncoderConfig
from lerobot_matt.policies.matt_diff.encoders.target_encoder import TargetEncoder, TargetEncoderConfig


@dataclass(frozen=True)
class FrameEncoderConfig:
    """map_encoder: None disables the map branch (ablation). target_encoder: the set encoder.
    cond_dim: width D of the fused per-step embedding c_t."""

    map_encoder: MapEncoderConfig | None = field(default_factory=MapEncoderConfig)
    target_encoder: TargetEncoderConfig = field(default_factory=TargetEncoderConfig)
    cond_dim: int = 128

    def __post_init__(self) -> None:
        check.positive_int("FrameEncoderConfig", "cond_dim", self.cond_dim)


class FrameEncoder(nn.Module):
    """Encodes one observation step into c_t. See the module docstring for shapes."""

    def __init__(self, config: FrameEncoderConfig) -> None:
        super().__init__()
        self.config = config
        self.map_encoder = MapEncoder(config.map_encoder) if config.map_encoder is not None else None
        self.target_encoder = TargetEncoder(config.target_encoder)
        width = config.target_encoder.dim
        if config.map_encoder is not None:
            width += config.map_encoder.embed_dim
            self.map_norm: nn.Module = nn.LayerNorm(config.map_encoder.embed_dim)
            # Stands in for z_map of the older frames when only the latest map_obs_steps are encoded.
            self.map_absent = nn.Parameter(torch.zeros(1, config.map_encoder.embed_dim))
        else:
            self.map_norm = nn.Identity()
        self.fuse = nn.Sequential(nn.Linear(width, config.cond_dim), nn.LayerNorm(config.cond_dim))

    @property
    def uses_map(self) -> bool:
        return self.map_encoder is not None

    def encode_map(self, ego_map: Tensor) -> Tensor:
        """ego_map (N, 4, S, S) -> z_map (N, E_m) (normalised)."""
        if self.map_encoder is None:
            raise ValueError("FrameEncoder was built without a map encoder")
        return self.map_norm(self.map_encoder(ego_map))

    def no_map(self, n: int) -> Tensor:
        """(n, E_m) copies of the learned embedding of a frame whose map is not encoded."""
        return self.map_absent.expand(n, -1)

    def fuse_parts(self, z_map: Tensor | None, z_target: Tensor) -> Tensor:
        """z_map (N, E_m) or None (ablation), z_target (N, E_t) -> c (N, D)."""
        parts = [z_target] if z_map is None else [z_map, z_target]
        return self.fuse(torch.cat(parts, dim=-1))

    def forward(self, ego_map: Tensor | None, targets: Tensor, mask: Tensor, pose: Tensor) -> Tensor:
        z_target = self.target_encoder(targets, mask, pose)  # (N, E_t)
        z_map = None
        if self.map_encoder is not None:
            if ego_map is None:
                raise ValueError("FrameEncoder was built with a map encoder but got ego_map=None")
            z_map = self.encode_map(ego_map)  # (N, E_m)
        return self.fuse_parts(z_map, z_target)
