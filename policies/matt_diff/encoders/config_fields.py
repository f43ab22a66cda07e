"""Encoder sub-configs built from the flat ``map_*`` / ``target_*`` / ``cond_dim`` policy-config fields.

MattDiffConfig and MattBcConfig declare the same encoder fields (flat, so that ``--policy.map_n_layers=4``
works on the command line); this is the one place that turns them into the encoders' own configs.
"""

from __future__ import annotations

from typing import Protocol

from lerobot_matt.policies.matt_diff.encoders.frame_encoder import FrameEncoderConfig
from lerobot_matt.policies.matt_diff.encoders.map_encoder import MapEncoderConfig
from lerobot_matt.policies.matt_diff.encoders.performer import PerformerConfig
from lerobot_matt.policies.matt_diff.encoders.target_encoder import TargetEncoderConfig


class EncoderFields(Protocol):
    """The encoder fields a policy config declares (names and meaning as in ``MattDiffConfig``)."""

    use_map_encoder: bool
    map_channels: int
    map_size: int
    map_input_pool: int
    map_stem_channels: tuple[int, ...]
    map_token_stages: tuple[int, ...]
    map_patch_sizes: tuple[int, ...]
    map_embed_dim: int
    map_n_heads: int
    map_n_layers: int
    map_n_features: int
    map_mlp_ratio: float
    map_dropout: float
    target_embed_dim: int
    target_n_heads: int
    target_n_layers: int
    target_ff_dim: int
    target_dropout: float
    sigma_bar_px: float
    target_position_scale_px: float
    cond_dim: int


def map_encoder_config_of(cfg: EncoderFields) -> MapEncoderConfig:
    return MapEncoderConfig(
        in_channels=cfg.map_channels,
        image_size=cfg.map_size,
        input_pool=cfg.map_input_pool,
        stem_channels=tuple(cfg.map_stem_channels),
        token_stages=tuple(cfg.map_token_stages),
        patch_sizes=tuple(cfg.map_patch_sizes),
        performer=PerformerConfig(
            dim=cfg.map_embed_dim,
            n_heads=cfg.map_n_heads,
            n_layers=cfg.map_n_layers,
            n_features=cfg.map_n_features,
            mlp_ratio=cfg.map_mlp_ratio,
            dropout=cfg.map_dropout,
        ),
    )


def target_encoder_config_of(cfg: EncoderFields) -> TargetEncoderConfig:
    return TargetEncoderConfig(
        dim=cfg.target_embed_dim,
        n_heads=cfg.target_n_heads,
        n_layers=cfg.target_n_layers,
        ff_dim=cfg.target_ff_dim,
        dropout=cfg.target_dropout,
        sigma_bar_px=cfg.sigma_bar_px,
        position_scale_px=cfg.target_position_scale_px,
    )


def frame_encoder_config_of(cfg: EncoderFields) -> FrameEncoderConfig:
    """Builds (and so validates, with messages naming each field) every encoder sub-config."""
    return FrameEncoderConfig(
        map_encoder=map_encoder_config_of(cfg) if cfg.use_map_encoder else None,
        target_encoder=target_encoder_config_of(cfg),
        cond_dim=cfg.cond_dim,
    )
