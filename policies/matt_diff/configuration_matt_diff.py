"""``MattDiffConfig``: LeRobot's DiffusionConfig plus the MATT-Diff encoders (``--policy.type=matt_diff``).

Tensor contract (B batch, T_o = ``n_obs_steps``, K slots, S ego-map side):
inputs ``observation.state (B, T_o, 3)`` world pose, ``observation.targets (B, T_o, K, 5)`` world-frame
beliefs, ``observation.target_mask (B, T_o, K)``, ``observation.ego_map (B, T_o, 4, S, S)``; training
target ``action (B, horizon, 2)``; inference returns ``n_action_steps`` (= T_a) actions per chunk,
starting at the current step. Paper: T_o = 6, horizon = 16, T_a = 4 (the ``paper`` preset).

The defaults are the ``cpu`` preset (small enough to train on 2 CPU cores).
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.utils.constants import OBS_STATE

from lerobot_matt.policies.matt_diff.encoders import FrameEncoderConfig, MapEncoderConfig, TargetEncoderConfig
from lerobot_matt.policies.matt_diff.encoders.config_fields import (
    frame_encoder_config_of,
    map_encoder_config_of,
    target_encoder_config_of,
)
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS
from lerobot_matt.policies.matt_diff.observation_features import (
    expected_input_shapes_of,
    validate_observation_features,
)


@PreTrainedConfig.register_subclass("matt_diff")
@dataclass
class MattDiffConfig(DiffusionConfig):
    """MATT-Diff policy configuration (inherits the U-Net, scheduler and optimiser fields of diffusion).

    Encoder fields: ``use_map_encoder`` (False = the paper's "w/o map encoder" ablation, a separately
    trained model), ``map_*`` (MapEncoderConfig / PerformerConfig), ``target_*`` (TargetEncoderConfig),
    ``cond_dim`` (width of the fused per-step embedding c_t; the U-Net is conditioned on T_o * cond_dim).
    ``noise_scheduler_type`` picks the sampler (DDPM or DDIM; training noise is the same for both),
    ``num_inference_steps`` the number of denoising steps. ``unnormalized_keys`` bypass the normaliser:
    the mask, the ego map, and the pose/beliefs, which the encoders turn egocentric in pixels and scale
    isotropically themselves (min-max per axis would distort the rigid transform).
    """

    # Horizons T_o / horizon / T_a (paper: 6 / 16 / 4; the cpu preset keeps 2 observation frames for speed).
    n_obs_steps: int = 2
    horizon: int = 16
    n_action_steps: int = 4
    drop_n_last_frames: int = 11  # horizon - n_action_steps - n_obs_steps + 1

    # Parent's ResNet is never built; keeps offline runs from trying to fetch weights.
    pretrained_backbone_weights: str | None = None

    # U-Net (LeRobot's DiffusionConditionalUnet1d).
    down_dims: tuple[int, ...] = (64, 128)
    kernel_size: int = 5
    n_groups: int = 8
    diffusion_step_embed_dim: int = 64

    # Noise scheduler.
    noise_scheduler_type: str = "DDIM"
    num_train_timesteps: int = 100
    num_inference_steps: int | None = 10

    # Map encoder.
    use_map_encoder: bool = True
    map_channels: int = 4
    map_size: int = 128
    map_stem_channels: tuple[int, ...] = (16, 32, 64)
    map_token_stages: tuple[int, ...] = (1, 2)
    map_patch_sizes: tuple[int, ...] = (4, 2)
    map_embed_dim: int = 64
    map_n_heads: int = 4
    map_n_layers: int = 2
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

    # The U-Net denoises actions in the agent frame (rotated by the current heading), and they are rotated
    # back to the world frame on output. Deliberately unlike the reference (world-frame actions): with
    # egocentric inputs the heading is otherwise unobservable, so "forward" in the ego map cannot be
    # mapped to a world-frame displacement. Rotated +-1 boxes reach sqrt(2), hence clip_sample_range.
    egocentric_actions: bool = True
    clip_sample_range: float = 1.5

    unnormalized_keys: tuple[str, ...] = (OBS_STATE, OBS_TARGETS, OBS_TARGET_MASK, OBS_EGO_MAP)

    # Reference lr (spec section 5); LeRobot's Adam + cosine schedule otherwise.
    optimizer_lr: float = 3e-4
    scheduler_warmup_steps: int = 100

    # Offline by default: the base default True makes lerobot-train demand a --policy.repo_id.
    push_to_hub: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.n_obs_steps < 1:
            raise ValueError(f"MattDiffConfig.n_obs_steps must be >= 1, got {self.n_obs_steps}")
        if not 1 <= self.n_action_steps <= self.horizon - self.n_obs_steps + 1:
            raise ValueError(
                f"MattDiffConfig.n_action_steps={self.n_action_steps} must be in "
                f"[1, horizon - n_obs_steps + 1 = {self.horizon - self.n_obs_steps + 1}]"
            )
        if self.num_inference_steps is not None and not (
            1 <= self.num_inference_steps <= self.num_train_timesteps
        ):
            raise ValueError(
                f"MattDiffConfig.num_inference_steps={self.num_inference_steps} must be in "
                f"[1, num_train_timesteps={self.num_train_timesteps}]"
            )
        if self.egocentric_actions and self.clip_sample and self.clip_sample_range < 2**0.5:
            raise ValueError(
                f"MattDiffConfig.clip_sample_range={self.clip_sample_range} must be >= sqrt(2) with "
                "egocentric_actions (a rotated [-1, 1]^2 action reaches sqrt(2))"
            )
        # Building the sub-configs validates every encoder field with a message naming it.
        self.frame_encoder_config()

    def map_encoder_config(self) -> MapEncoderConfig:
        return map_encoder_config_of(self)

    def target_encoder_config(self) -> TargetEncoderConfig:
        return target_encoder_config_of(self)

    def frame_encoder_config(self) -> FrameEncoderConfig:
        return frame_encoder_config_of(self)

    def expected_input_shapes(self) -> dict[str, str]:
        """Feature key -> expected shape as text (K = number of target slots, taken from the data)."""
        return expected_input_shapes_of(self)

    def validate_features(self) -> None:
        """Replaces diffusion's "needs an image or environment_state" check with MATT-Diff's inputs.

        Raises ValueError naming every missing or mis-shaped feature and its expected shape.
        """
        validate_observation_features(self, owner="MattDiffConfig")
