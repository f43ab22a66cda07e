"""``MattDiffConfig``: LeRobot's DiffusionConfig plus the MATT-Diff encoders (``--policy.type=matt_diff``).

Tensor contract (B batch, T_o = ``n_obs_steps``, K slots, S ego-map side):
inputs ``observation.state (B, T_o, 3)`` world pose, ``observation.targets (B, T_o, K, 5)`` world-frame
beliefs, ``observation.target_mask (B, T_o, K)``, ``observation.ego_map (B, T_o, 4, S, S)``; training
target ``action (B, horizon, 2)``; inference returns ``n_action_steps`` (= T_a) actions per chunk,
starting at the current step. Paper: T_o = 6, horizon = 16, T_a = 4 (the ``paper`` preset).

The defaults are the recipe: the ``cpu`` preset (small enough to train on 2 CPU cores), with which the
shipped model was trained and is sampled. ``config_version`` is the saved-config format; a config saved
by an older version loads through ``config_migration.migrate``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.optim.optimizers import AdamConfig
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig

from lerobot_matt.compat import saved_config_migration
from lerobot_matt.envs.world import validation as check
from lerobot_matt.policies.fused_adam import FusedAdamConfig
from lerobot_matt.policies.matt_diff.config_migration import VersionedConfig
from lerobot_matt.policies.matt_diff.encoders.encoder_fields import MattEncoderFields
from lerobot_matt.policies.matt_diff.features import OBSERVATION_KEYS
from lerobot_matt.policies.matt_diff.safe_sampling import SafetyDynamics


@PreTrainedConfig.register_subclass("matt_diff")
@dataclass
class MattDiffConfig(MattEncoderFields, VersionedConfig, DiffusionConfig):
    """MATT-Diff policy configuration (inherits the U-Net, scheduler and optimiser fields of diffusion).

    Encoder fields (``use_map_encoder``, ``map_*``, ``target_*``, ``cond_dim``) and ``validate_features``:
    ``MattEncoderFields``; the U-Net is conditioned on T_o * cond_dim (+ the ego motion).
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
    # Scale of the initial noise of each draw (1 = LeRobot's sampler; 0 = one deterministic chunk per
    # observation). With DDIM (eta = 0) this is all the sampling randomness; DDPM still adds its per-step
    # noise. Lower values keep the draws near the conditional's densest modes (0.15 was chosen for the
    # shipped model on held-out plans; the paper preset keeps 1). Beyond the paper.
    sample_temperature: float = 0.15
    # The temperature of safe sampling's candidate draws: one draw that is executed as it comes wants to
    # stay near the densest mode, candidates to choose among want spread (docs/experiments.md, 9 and 11).
    safe_sample_temperature: float = 1.0

    # The ego maps of only the latest map_obs_steps observation steps are encoded (None = all T_o, the
    # paper); older steps keep their targets and poses, their map is a learned embedding.
    map_obs_steps: int | None = 1

    # The U-Net denoises actions in the agent frame (rotated by the current heading), and they are rotated
    # back to the world frame on output. Deliberately unlike the reference (world-frame actions): with
    # egocentric inputs the heading is otherwise unobservable, so "forward" in the ego map cannot be
    # mapped to a world-frame displacement. Rotated +-1 boxes reach sqrt(2), hence clip_sample_range.
    egocentric_actions: bool = True
    clip_sample_range: float = 1.5

    # The agent's earlier poses in the current agent frame (px / motion_scale_px, rad) join the U-Net
    # conditioning: without them the momentum state of the dynamics is unobservable (see ego_motion).
    # Deliberately beyond the paper, which conditions on the per-frame embeddings alone.
    motion_input: bool = True
    motion_scale_px: float = 10.0

    # The distance to the nearest obstacle in each of clearance_sectors directions within
    # clearance_range_cells of the current ego map (encoders/clearance.py) joins the U-Net conditioning:
    # the map tokens are coarser than the few px by which the footprint clears a wall. Beyond the paper.
    clearance_input: bool = True
    clearance_sectors: int = 16
    clearance_range_cells: int = 20

    # Safe sampling (policies/matt_diff/safe_sampling.py): draw safe_n_candidates chunks in one batched
    # pass and execute the one with the best swept clearance in the observation's own ego map (capped
    # at safe_comfort_px; among ties the one that keeps the agent's direction of motion); stop-and-turn
    # when none clears. The dynamics fields
    # (None = read from the training dataset's provenance, meta/matt_build.json) are what the chunk's
    # motion is predicted with. Beyond the paper, which names constrained inference as future work.
    safe_sampling: bool = True
    safe_n_candidates: int = 8
    safe_comfort_px: float = 10.0
    safe_margin_px: float = 0.5
    # Predict a chunk's motion with the momentum identified online from the observed poses and the
    # executed commands (momentum_estimate.py; safe_momentum is then the prior), so that one config
    # matches the dynamics of the env it runs in (the paper protocol has none, the training data 0.5).
    safe_identify_momentum: bool = True
    safe_max_step_px: float | None = None
    safe_momentum: float | None = None
    safe_footprint_px: float | None = None
    safe_px_per_cell: float | None = None

    # Actions are already fractions of max_step in [-1, 1] (the env's action space), so they are not
    # normalised: per-axis min-max stats would shift and scale x and y differently, and the agent-frame
    # rotation of egocentric_actions is only exact on the unshifted, isotropic values.
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MIN_MAX,
            "ACTION": NormalizationMode.IDENTITY,
        }
    )

    unnormalized_keys: tuple[str, ...] = OBSERVATION_KEYS

    # The reference implementation's learning rate; LeRobot's Adam + cosine schedule otherwise.
    optimizer_lr: float = 3e-4
    # DiffusionConfig's Adam on torch's fused kernel (policies/fused_adam.py); the same update, and on CPU
    # torch otherwise loops over the parameter tensors (a tenth of the cpu preset's step). False: LeRobot's.
    optimizer_fused: bool = True
    scheduler_warmup_steps: int = 100

    # Offline by default: the base default True makes lerobot-train demand a --policy.repo_id.
    push_to_hub: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        self.check_config_version()
        # The executed actions start at the current step, index T_o - 1 of the sampled trajectory.
        check.chunk_horizons(
            "MattDiffConfig", self.n_obs_steps, self.horizon, self.n_action_steps, self.n_obs_steps - 1
        )
        if self.num_inference_steps is not None and not (
            1 <= self.num_inference_steps <= self.num_train_timesteps
        ):
            raise ValueError(
                f"MattDiffConfig.num_inference_steps={self.num_inference_steps} must be in "
                f"[1, num_train_timesteps={self.num_train_timesteps}]"
            )
        if self.map_obs_steps is not None and not 1 <= self.map_obs_steps <= self.n_obs_steps:
            raise ValueError(
                f"MattDiffConfig.map_obs_steps={self.map_obs_steps} must be None or in [1, n_obs_steps]"
            )
        if self.safe_sampling and not self.use_map_encoder:
            raise ValueError(
                "MattDiffConfig.safe_sampling checks chunks against the ego map, which use_map_encoder=False "
                "does not read: set safe_sampling=False (--policy.safe_sampling=false) for the no-map model"
            )
        check.each_field(self, check.positive, "safe_n_candidates", "safe_comfort_px", "motion_scale_px")
        check.each_field(self, check.positive_int, "clearance_sectors", "clearance_range_cells")
        check.non_negative("MattDiffConfig", "sample_temperature", self.sample_temperature)
        check.non_negative("MattDiffConfig", "safe_sample_temperature", self.safe_sample_temperature)
        if self.clearance_input and not self.use_map_encoder:
            raise ValueError(
                "MattDiffConfig.clearance_input reads the ego map, which use_map_encoder=False does not: "
                "set clearance_input=False (--policy.clearance_input=false) for the no-map model"
            )
        if self.safe_dynamics_known:
            self.safety_dynamics()  # validates the values, naming the field
        if self.egocentric_actions and self.clip_sample and self.clip_sample_range < 2**0.5:
            raise ValueError(
                f"MattDiffConfig.clip_sample_range={self.clip_sample_range} must be >= sqrt(2) with "
                "egocentric_actions (a rotated [-1, 1]^2 action reaches sqrt(2))"
            )
        # Building the sub-configs validates every encoder field with a message naming it.
        self.frame_encoder_config()

    @property
    def safe_dynamics_known(self) -> bool:
        return None not in (
            self.safe_max_step_px,
            self.safe_momentum,
            self.safe_footprint_px,
            self.safe_px_per_cell,
        )

    def set_safety_dynamics_from_provenance(self, env_params: dict) -> None:
        """Fill the unset ``safe_*`` dynamics fields from a dataset's recorded env parameters."""
        agent, ego = env_params["agent"], env_params["ego"]
        if self.safe_max_step_px is None:
            self.safe_max_step_px = float(agent["max_step"])
        if self.safe_momentum is None:
            self.safe_momentum = float(agent["momentum"])
        if self.safe_footprint_px is None:
            self.safe_footprint_px = float(agent["footprint_px"])
        if self.safe_px_per_cell is None:
            self.safe_px_per_cell = float(ego["px_per_cell"])
        self.safety_dynamics()

    def safety_dynamics(self) -> SafetyDynamics:
        """The dynamics safe sampling predicts with; raises naming the unset fields."""
        missing = [
            name
            for name in ("safe_max_step_px", "safe_momentum", "safe_footprint_px", "safe_px_per_cell")
            if getattr(self, name) is None
        ]
        if missing:
            raise ValueError(
                f"MattDiffConfig: safe_sampling needs {missing}; they are read from the training "
                "dataset's meta/matt_build.json, or set them (e.g. --policy.safe_momentum=0.5)"
            )
        try:
            return SafetyDynamics(
                max_step_px=float(self.safe_max_step_px),  # type: ignore[arg-type]
                momentum=float(self.safe_momentum),  # type: ignore[arg-type]
                footprint_px=float(self.safe_footprint_px),  # type: ignore[arg-type]
                px_per_cell=float(self.safe_px_per_cell),  # type: ignore[arg-type]
                ego_size=self.map_size,
                margin_px=self.safe_margin_px,
            )
        except ValueError as exc:
            raise ValueError(f"MattDiffConfig.safe_*: {exc}") from None

    def get_optimizer_preset(self) -> AdamConfig:
        if not self.optimizer_fused:
            return super().get_optimizer_preset()
        return FusedAdamConfig(
            lr=self.optimizer_lr,
            betas=self.optimizer_betas,
            eps=self.optimizer_eps,
            weight_decay=self.optimizer_weight_decay,
        )

    @property
    def motion_dim(self) -> int:
        """Width of the ego-motion conditioning: 3 per earlier observation step (0 when off)."""
        return 3 * (self.n_obs_steps - 1) if self.motion_input else 0

    @property
    def clearance_dim(self) -> int:
        """Width of the clearance-scan conditioning: one per sector (0 when off)."""
        return self.clearance_sectors if self.clearance_input else 0

    @property
    def global_cond_dim(self) -> int:
        """Width of the U-Net's global conditioning: T_o * cond_dim + motion_dim + clearance_dim."""
        return self.n_obs_steps * self.cond_dim + self.motion_dim + self.clearance_dim


saved_config_migration.apply()
