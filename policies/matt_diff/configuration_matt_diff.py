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

from lerobot.configs import FeatureType, PreTrainedConfig
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.policies.matt_diff.encoders import (
    FrameEncoderConfig,
    MapEncoderConfig,
    PerformerConfig,
    TargetEncoderConfig,
)
from lerobot_matt.policies.matt_diff.features import (
    ACTION_DIM,
    OBS_EGO_MAP,
    OBS_TARGET_MASK,
    OBS_TARGETS,
    STATE_DIM,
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
        return MapEncoderConfig(
            in_channels=self.map_channels,
            image_size=self.map_size,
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
        return FrameEncoderConfig(
            map_encoder=self.map_encoder_config() if self.use_map_encoder else None,
            target_encoder=self.target_encoder_config(),
            cond_dim=self.cond_dim,
        )

    def expected_input_shapes(self) -> dict[str, str]:
        """Feature key -> expected shape as text (K = number of target slots, taken from the data)."""
        shapes = {
            OBS_STATE: f"({STATE_DIM},)",
            OBS_TARGETS: "(K, 5)",
            OBS_TARGET_MASK: "(K,)",
        }
        if self.use_map_encoder:
            shapes[OBS_EGO_MAP] = str((self.map_channels, self.map_size, self.map_size))
        return shapes

    def validate_features(self) -> None:
        """Replaces diffusion's "needs an image or environment_state" check with MATT-Diff's inputs.

        Raises ValueError naming every missing or mis-shaped feature and its expected shape.
        """
        feats = self.input_features
        targets = feats.get(OBS_TARGETS)
        n_slots = targets.shape[0] if targets is not None and len(targets.shape) == 2 else None
        problems = []
        for key, expected in self.expected_input_shapes().items():
            if key not in feats:
                problems.append(f"missing input feature '{key}' (expected shape {expected})")
                continue
            shape = tuple(feats[key].shape)
            if key == OBS_TARGETS:
                ok = len(shape) == 2 and shape[1] == 5
            elif key == OBS_TARGET_MASK:
                ok = n_slots is not None and shape == (n_slots,)
                expected = expected if n_slots is None else f"({n_slots},) (K from '{OBS_TARGETS}')"
            else:
                ok = str(shape) == expected
            if not ok:
                problems.append(f"input feature '{key}' has shape {shape}, expected {expected}")
            elif feats[key].type is not FeatureType.STATE:
                problems.append(
                    f"input feature '{key}' has type {feats[key].type}, expected STATE (an array)"
                )
        action = self.output_features.get(ACTION)
        if action is None or tuple(action.shape) != (ACTION_DIM,):
            got = "missing" if action is None else f"shape {tuple(action.shape)}"
            problems.append(f"output feature '{ACTION}' is {got}, expected shape ({ACTION_DIM},)")
        if problems:
            raise ValueError("MattDiffConfig: the dataset/env features do not fit: " + "; ".join(problems))
