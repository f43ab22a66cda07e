"""``MattBcConfig``: the behaviour-cloning baseline (``--policy.type=matt_bc``).

Same inputs, encoders and normalisation rules as ``MattDiffConfig`` (the encoder fields have the same
names and defaults, so a matt_diff flag such as ``--policy.map_n_layers=4`` means the same here); a
deterministic MLP head replaces the diffusion U-Net. Tensor contract (B batch, T_o = ``n_obs_steps``,
H = ``horizon``): inputs ``observation.* (B, T_o, ...)`` as for matt_diff, training target
``action (B, H, 2)`` starting at the current step; inference executes ``n_action_steps`` of each chunk.
The defaults are the ``cpu`` preset.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamWConfig
from lerobot.optim.schedulers import DiffuserSchedulerConfig
from lerobot.utils.constants import OBS_STATE

from lerobot_matt.policies.matt_diff.encoders import FrameEncoderConfig, MapEncoderConfig, TargetEncoderConfig
from lerobot_matt.policies.matt_diff.encoders.config_fields import (
    frame_encoder_config_of,
    map_encoder_config_of,
    target_encoder_config_of,
)
from lerobot_matt.policies.matt_diff.features import ACTION_DIM, OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS
from lerobot_matt.policies.matt_diff.observation_features import (
    observation_keys_of,
    validate_observation_features,
)


@PreTrainedConfig.register_subclass("matt_bc")
@dataclass
class MattBcConfig(PreTrainedConfig):
    """BC policy configuration.

    Horizons: ``n_obs_steps`` frames of history (T_o), ``horizon`` actions regressed per chunk (from the
    current step on; the reference trained on the action one step after the window, spec 8.2.5),
    ``n_action_steps`` of them executed before re-planning.
    Encoders: ``use_map_encoder``, ``map_*``, ``target_*``, ``sigma_bar_px``, ``cond_dim`` exactly as in
    ``MattDiffConfig``. Head: ``head_hidden_dims`` (GELU MLP from T_o * cond_dim to horizon * 2).
    ``heading_input`` appends (cos theta, sin theta) of every frame to its embedding: actions are
    world-frame (dx, dy) while the encodings are agent-frame, so without it the heading is unobservable
    whenever no target is detected. Off by default, i.e. the paper's inputs, the same as matt_diff.
    ``unnormalized_keys`` bypass the normaliser (mask, ego map, and the pose/beliefs that the encoders make
    egocentric themselves); actions are min-max normalised to [-1, 1] and the MSE is taken there.
    Optimiser: AdamW with a cosine schedule and warm-up (as matt_diff's LeRobot schedule).
    """

    n_obs_steps: int = 2
    horizon: int = 8
    n_action_steps: int = 4

    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MIN_MAX,
            "ACTION": NormalizationMode.MIN_MAX,
        }
    )

    # Map encoder (MattDiffConfig names and defaults).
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

    # Target encoder (MattDiffConfig names and defaults).
    target_embed_dim: int = 64
    target_n_heads: int = 4
    target_n_layers: int = 1
    target_ff_dim: int = 128
    target_dropout: float = 0.0
    sigma_bar_px: float = 250.0
    target_position_scale_px: float = 256.0

    # Fusion and head.
    cond_dim: int = 64
    head_hidden_dims: tuple[int, ...] = (256, 256)
    heading_input: bool = False

    unnormalized_keys: tuple[str, ...] = (OBS_STATE, OBS_TARGETS, OBS_TARGET_MASK, OBS_EGO_MAP)

    # Optimiser (reference BC: AdamW, wd 1e-6; lr as matt_diff's cpu preset).
    optimizer_lr: float = 3e-4
    optimizer_betas: tuple[float, float] = (0.9, 0.999)
    optimizer_eps: float = 1e-8
    optimizer_weight_decay: float = 1e-6
    optimizer_grad_clip_norm: float = 10.0
    scheduler_name: str = "cosine"
    scheduler_warmup_steps: int = 100

    # Offline by default: the base default True makes lerobot-train demand a --policy.repo_id.
    push_to_hub: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("n_obs_steps", "horizon", "n_action_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"MattBcConfig.{name} must be an int >= 1, got {value!r}")
        if self.n_action_steps > self.horizon:
            raise ValueError(
                f"MattBcConfig.n_action_steps={self.n_action_steps} must be <= horizon={self.horizon}"
            )
        if not self.head_hidden_dims or any(
            isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in self.head_hidden_dims
        ):
            raise ValueError(
                f"MattBcConfig.head_hidden_dims must be positive ints, got {self.head_hidden_dims!r}"
            )
        if self.optimizer_lr <= 0:
            raise ValueError(f"MattBcConfig.optimizer_lr must be > 0, got {self.optimizer_lr!r}")
        if self.scheduler_warmup_steps < 0:
            raise ValueError(
                f"MattBcConfig.scheduler_warmup_steps must be >= 0, got {self.scheduler_warmup_steps!r}"
            )
        # Building the sub-configs validates every encoder field with a message naming it.
        self.frame_encoder_config()

    # ---- encoders (same construction as MattDiffConfig) -------------------------------------------

    def map_encoder_config(self) -> MapEncoderConfig:
        return map_encoder_config_of(self)

    def target_encoder_config(self) -> TargetEncoderConfig:
        return target_encoder_config_of(self)

    def frame_encoder_config(self) -> FrameEncoderConfig:
        return frame_encoder_config_of(self)

    # ---- features ----------------------------------------------------------------------------------

    @property
    def observation_keys(self) -> tuple[str, ...]:
        """The observation features the policy reads (the ego map only with the map encoder)."""
        return observation_keys_of(self)

    @property
    def action_dim(self) -> int:
        return ACTION_DIM

    def validate_features(self) -> None:
        """Raise ValueError naming every missing or mis-shaped feature and its expected shape."""
        validate_observation_features(self, owner="MattBcConfig")

    # ---- LeRobot hooks -----------------------------------------------------------------------------

    @property
    def observation_delta_indices(self) -> list[int]:
        return list(range(1 - self.n_obs_steps, 1))

    @property
    def action_delta_indices(self) -> list[int]:
        return list(range(self.horizon))

    @property
    def reward_delta_indices(self) -> None:
        return None

    def get_optimizer_preset(self) -> AdamWConfig:
        return AdamWConfig(
            lr=self.optimizer_lr,
            betas=self.optimizer_betas,
            eps=self.optimizer_eps,
            weight_decay=self.optimizer_weight_decay,
            grad_clip_norm=self.optimizer_grad_clip_norm,
        )

    def get_scheduler_preset(self) -> DiffuserSchedulerConfig:
        return DiffuserSchedulerConfig(name=self.scheduler_name, num_warmup_steps=self.scheduler_warmup_steps)
