"""``MattEncoderFields``: the encoder fields every MATT policy config inherits (matt_diff, matt_bc).

The fields are flat on the policy config, so that ``--policy.map_n_layers=4`` works on the command line
for every policy type and the saved ``config.json`` lists them at the top level; this is the one place
that declares them, documents them and turns them into the encoders' own configs.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot_matt.policies.matt_diff.encoders.frame_encoder import FrameEncoderConfig
from lerobot_matt.policies.matt_diff.encoders.map_encoder import MapEncoderConfig
from lerobot_matt.policies.matt_diff.encoders.performer import PerformerConfig
from lerobot_matt.policies.matt_diff.encoders.target_encoder import TargetEncoderConfig
from lerobot_matt.policies.matt_diff.features import (
    expected_input_shapes,
    observation_keys,
    validate_observation_features,
)


@dataclass
class MattEncoderFields:
    """Encoder fields (defaults: the ``cpu`` preset).

    ``use_map_encoder``: False is the paper's "w/o map encoder" ablation (a separately trained model that
    reads no ego map). ``map_*``: the map encoder (``MapEncoderConfig``; ``map_channels`` x ``map_size``
    x ``map_size`` ego map, ``map_input_pool``, ``map_stem_channels``, ``map_token_stages``,
    ``map_patch_sizes``) and its Performer (``PerformerConfig``: ``map_embed_dim``, ``map_n_heads``,
    ``map_n_layers``, ``map_n_features``, ``map_mlp_ratio``, ``map_dropout``). ``target_*``,
    ``sigma_bar_px`` (undetected prior Sigma_bar = sigma_bar_px^2 I) and ``target_position_scale_px``:
    the target set encoder (``TargetEncoderConfig``). ``cond_dim``: width of the fused per-step
    embedding c_t.

    A policy config lists this class first among its bases, so that its ``validate_features`` (the
    observation contract of ``policies/matt_diff/features.py``) replaces the parent's.
    """

    # Map encoder.
    use_map_encoder: bool = True
    map_channels: int = 4
    map_size: int = 128
    map_input_pool: int = 2
    map_stem_channels: tuple[int, ...] = (16, 32, 64)
    map_token_stages: tuple[int, ...] = (2,)
    map_patch_sizes: tuple[int, ...] = (1,)
    map_embed_dim: int = 64
    map_n_heads: int = 4
    map_n_layers: int = 1
    map_n_features: int = 32
    map_mlp_ratio: float = 2.0
    map_dropout: float = 0.0

    # Target encoder.
    target_embed_dim: int = 64
    target_n_heads: int = 4
    target_n_layers: int = 1
    target_ff_dim: int = 128
    target_dropout: float = 0.0
    sigma_bar_px: float = 250.0
    target_position_scale_px: float = 256.0

    # Fusion.
    cond_dim: int = 64

    def map_encoder_config(self) -> MapEncoderConfig:
        return MapEncoderConfig(
            in_channels=self.map_channels,
            image_size=self.map_size,
            input_pool=self.map_input_pool,
            stem_channels=tuple(self.map_stem_channels),
            token_stages=tuple(self.map_token_stages),
            patch_sizes=tuple(self.map_patch_sizes),
            performer=PerformerConfig(
                dim=self.map_embed_dim,
                n_heads=self.map_n_heads,
                n_layers=self.map_n_layers,
                n_features=self.map_n_features,
                mlp_ratio=self.map_mlp_ratio,
                dropout=self.map_dropout,
            ),
        )

    def target_encoder_config(self) -> TargetEncoderConfig:
        return TargetEncoderConfig(
            dim=self.target_embed_dim,
            n_heads=self.target_n_heads,
            n_layers=self.target_n_layers,
            ff_dim=self.target_ff_dim,
            dropout=self.target_dropout,
            sigma_bar_px=self.sigma_bar_px,
            position_scale_px=self.target_position_scale_px,
        )

    def frame_encoder_config(self) -> FrameEncoderConfig:
        """Builds (and so validates, with messages naming each field) every encoder sub-config."""
        return FrameEncoderConfig(
            map_encoder=self.map_encoder_config() if self.use_map_encoder else None,
            target_encoder=self.target_encoder_config(),
            cond_dim=self.cond_dim,
        )

    # ---- what the encoders read (the observation contract) -----------------------------------------

    @property
    def observation_keys(self) -> tuple[str, ...]:
        """The observation features the policy reads (the ego map only with the map encoder)."""
        return observation_keys(self.use_map_encoder)

    def expected_input_shapes(self) -> dict[str, str]:
        """Feature key -> expected shape as text (K = number of target slots, taken from the data)."""
        return expected_input_shapes(self)  # type: ignore[arg-type]

    def validate_features(self) -> None:
        """Raise ValueError naming every missing or mis-shaped feature and its expected shape (replaces
        diffusion's "needs an image or environment_state" check)."""
        validate_observation_features(self, owner=type(self).__name__)  # type: ignore[arg-type]
