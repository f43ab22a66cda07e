"""``MattBcConfig``: the behaviour-cloning baseline (``--policy.type=matt_bc``).

Same inputs, encoders and normalisation rules as ``MattDiffConfig`` (both inherit the encoder fields
of ``MattEncoderFields``, so a matt_diff flag such as ``--policy.map_n_layers=4`` means the same here); a
deterministic MLP head replaces the diffusion U-Net. Tensor contract (B batch, T_o = ``n_obs_steps``,
H = ``horizon``): inputs ``observation.* (B, T_o, ...)`` as for matt_diff, training target
``action (B, H, 2)`` starting at the current step; inference executes ``n_action_steps`` of each chunk.
The defaults are the ``cpu`` preset. ``config_version``: the saved-config format (an older save loads
through ``policies/matt_diff/config_migration.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamWConfig
from lerobot.optim.schedulers import DiffuserSchedulerConfig

from lerobot_matt.compat import saved_config_migration
from lerobot_matt.envs.world import validation as check
from lerobot_matt.policies.matt_diff.config_migration import VersionedConfig
from lerobot_matt.policies.matt_diff.encoders.encoder_fields import MattEncoderFields
from lerobot_matt.policies.matt_diff.features import ACTION_DIM, OBSERVATION_KEYS


@PreTrainedConfig.register_subclass("matt_bc")
@dataclass
class MattBcConfig(MattEncoderFields, VersionedConfig, PreTrainedConfig):
    """BC policy configuration.

    Horizons: ``n_obs_steps`` frames of history (T_o), ``horizon`` actions regressed per chunk (from the
    current step on; deliberately unlike the reference BC, which trained on the action one step after
    the observation window), ``n_action_steps`` of them executed before re-planning.
    Encoder fields (``use_map_encoder``, ``map_*``, ``target_*``, ``cond_dim``) and ``validate_features``:
    ``MattEncoderFields``. Head: ``head_hidden_dims`` (GELU MLP from T_o * cond_dim to horizon * 2).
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

    # Head.
    head_hidden_dims: tuple[int, ...] = (256, 256)
    heading_input: bool = False

    unnormalized_keys: tuple[str, ...] = OBSERVATION_KEYS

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
        self.check_config_version()
        # The executed actions start at the current step, the first of the regressed chunk.
        check.chunk_horizons("MattBcConfig", self.n_obs_steps, self.horizon, self.n_action_steps, 0)
        if not self.head_hidden_dims or any(
            isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in self.head_hidden_dims
        ):
            raise ValueError(
                f"MattBcConfig.head_hidden_dims must be positive ints, got {self.head_hidden_dims!r}"
            )
        check.each_field(self, check.positive, "optimizer_lr")
        check.int_at_least("MattBcConfig", "scheduler_warmup_steps", self.scheduler_warmup_steps, 0)
        # Building the sub-configs validates every encoder field with a message naming it.
        self.frame_encoder_config()

    # ---- features ----------------------------------------------------------------------------------

    @property
    def action_dim(self) -> int:
        return ACTION_DIM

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


saved_config_migration.apply()
