"""MATT-Diff policy: LeRobot's diffusion policy (U-Net, noise scheduler, loss, sampling, queues) with the
observation encoding replaced by the MATT-Diff map and target encoders.

Tensor contract (B batch, T_o = ``config.n_obs_steps``, T_a = ``config.n_action_steps``, H = ``horizon``,
K slots, S ego-map side, D = ``config.cond_dim``):

* training batch: ``observation.state (B, T_o, 3)``, ``observation.targets (B, T_o, K, 5)``,
  ``observation.target_mask (B, T_o, K)``, ``observation.ego_map (B, T_o, 4, S, S)``,
  ``action (B, H, 2)`` (normalised), ``action_is_pad (B, H)``;
* per frame t: c_t = FrameEncoder(ego_map_t, targets_t, mask_t, pose_t) (B, D);
  o_t = [c_(t-T_o+1), ..., c_t, m_t] -> U-Net global conditioning (B, T_o * D + M), where
  m_t = ego_motion(pose_(t-T_o+1 .. t)) (B, 3 (T_o - 1)) when ``motion_input``, followed by
  clearance_scan(ego_map_t) (B, clearance_sectors) when ``clearance_input`` (M = their total width);
* ``predict_action_chunk`` returns (B, T_a, 2) = actions for steps t .. t+T_a-1
  (the sampled trajectory covers t-T_o+1 .. t-T_o+H); ``select_action`` returns (B, 2).

At inference each frame is encoded once (in ``select_action``) and its embedding c_t is cached in the
policy's observation queue, so a new chunk reuses the embeddings of the previous T_o - 1 frames.
"""

from __future__ import annotations

import json
from collections import deque
from pathlib import Path
from typing import Any

import torch
from einops import rearrange, repeat
from lerobot.policies.diffusion.modeling_diffusion import (
    DiffusionConditionalUnet1d,
    DiffusionModel,
    DiffusionPolicy,
    _make_noise_scheduler,
)
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.policies.utils import populate_queues
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE
from lerobot.utils.import_utils import require_package
from torch import Tensor, nn

from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.encoders import FrameEncoder
from lerobot_matt.policies.matt_diff.encoders.clearance import clearance_scan
from lerobot_matt.policies.matt_diff.encoders.egocentric import (
    agent_to_world_vectors,
    ego_motion,
    world_to_agent_vectors,
)
from lerobot_matt.policies.matt_diff.fast_mish import replace_mish
from lerobot_matt.policies.matt_diff.features import (
    OBS_EGO_MAP,
    OBS_TARGET_MASK,
    OBS_TARGETS,
    check_observation_batch,
)
from lerobot_matt.policies.matt_diff.momentum_estimate import MomentumEstimate
from lerobot_matt.policies.matt_diff.safe_sampling import SafetyCounters, select_chunk

# Queue keys of the cached per-frame embeddings z_map / z_target (internal; never dataset or env keys).
OBS_MATT_MAP = "observation.matt_diff_map"
OBS_MATT_TARGET = "observation.matt_diff_target"


def _current_map(batch: dict[str, Tensor]) -> Tensor | None:
    """The current frame's ego map (B, 4, S, S) of a window batch (B, T_o, 4, S, S), if it has one."""
    maps = batch.get(OBS_EGO_MAP)
    return None if maps is None else maps[:, -1]


class MattDiffModel(DiffusionModel):
    """Stateless core: encoders + LeRobot's conditional U-Net and noise scheduler."""

    def __init__(self, config: MattDiffConfig) -> None:
        # Skip DiffusionModel.__init__ (it builds ResNet encoders and sizes the U-Net for them).
        nn.Module.__init__(self)
        self.config = config
        self.frame_encoder = FrameEncoder(config.frame_encoder_config())
        self.unet = DiffusionConditionalUnet1d(config, global_cond_dim=config.global_cond_dim)
        # The same Mish with less CPU work (fast_mish.py; no parameters, the state dict is unchanged).
        replace_mish(self.unet)
        if config.compile_model:
            self.unet = torch.compile(self.unet, mode=config.compile_mode)  # type: ignore[assignment]
        self.noise_scheduler = _make_noise_scheduler(
            config.noise_scheduler_type,
            num_train_timesteps=config.num_train_timesteps,
            beta_start=config.beta_start,
            beta_end=config.beta_end,
            beta_schedule=config.beta_schedule,
            clip_sample=config.clip_sample,
            clip_sample_range=config.clip_sample_range,
            prediction_type=config.prediction_type,
        )
        self.num_inference_steps = (
            config.num_inference_steps
            if config.num_inference_steps is not None
            else self.noise_scheduler.config.num_train_timesteps
        )

    def check_batch(self, batch: dict[str, Tensor], with_time: bool) -> None:
        """Raise ValueError naming a missing key or a wrong shape (``with_time``: (B, T_o, ...) tensors)."""
        check_observation_batch(self.config, batch, with_time, owner="MattDiff")

    def encode_frames(self, batch: dict[str, Tensor]) -> Tensor:
        """Single frames (no time axis): state (N, 3), targets (N, K, 5), mask (N, K), ego_map (N, 4, S, S)
        -> c (N, D), each frame as the current frame of a window (its map encoded)."""
        z_map, z_target = self.encode_frame_parts(batch)
        return self.frame_encoder.fuse_parts(z_map, z_target)

    def encode_frame_parts(self, batch: dict[str, Tensor]) -> tuple[Tensor | None, Tensor]:
        """Single frames -> (z_map (N, E_m) or None without the map encoder, z_target (N, E_t))."""
        enc = self.frame_encoder
        z_target = enc.target_encoder(batch[OBS_TARGETS], batch[OBS_TARGET_MASK], batch[OBS_STATE])
        z_map = enc.encode_map(batch[OBS_EGO_MAP]) if self.config.use_map_encoder else None
        return z_map, z_target

    def fuse_window(self, z_map: Tensor | None, z_target: Tensor) -> Tensor:
        """z_map (B, T_o, E_m) or None, z_target (B, T_o, E_t) -> c (B, T_o, D); the maps of the frames
        before the latest ``map_obs_steps`` are replaced by the learned absent-map embedding."""
        b, t = z_target.shape[:2]
        k = self.config.map_obs_steps
        if z_map is not None and k is not None and k < t:
            z_map = torch.cat(
                [repeat(self.frame_encoder.no_map(1), "1 e -> b t e", b=b, t=t - k), z_map[:, t - k :]], 1
            )
        flat_map = None if z_map is None else rearrange(z_map, "b t e -> (b t) e")
        c = self.frame_encoder.fuse_parts(flat_map, rearrange(z_target, "b t e -> (b t) e"))
        return rearrange(c, "(b t) d -> b t d", b=b)

    def encode_observations(self, batch: dict[str, Tensor]) -> Tensor:
        """Windows (B, T_o, ...) -> per-step embeddings (B, T_o, D); only the latest ``map_obs_steps``
        ego maps are encoded."""
        self.check_batch(batch, with_time=True)
        b, t = batch[OBS_STATE].shape[:2]
        enc = self.frame_encoder
        flat = {
            k: rearrange(batch[k], "b t ... -> (b t) ...") for k in (OBS_STATE, OBS_TARGETS, OBS_TARGET_MASK)
        }
        z_target = rearrange(
            enc.target_encoder(flat[OBS_TARGETS], flat[OBS_TARGET_MASK], flat[OBS_STATE]),
            "(b t) e -> b t e",
            b=b,
        )
        z_map = None
        if self.config.use_map_encoder:
            k = t if self.config.map_obs_steps is None else min(self.config.map_obs_steps, t)
            maps = rearrange(batch[OBS_EGO_MAP][:, t - k :], "b t ... -> (b t) ...")
            z_map = rearrange(enc.encode_map(maps), "(b t) e -> b t e", b=b)  # (B, k, E_m)
            if k < t:
                z_map = torch.cat([z_map.new_zeros(b, t - k, z_map.shape[-1]), z_map], dim=1)
        return self.fuse_window(z_map, z_target)

    def global_conditioning(self, cond: Tensor, poses: Tensor, ego_map: Tensor | None) -> Tensor:
        """cond (B, T_o, D) embeddings, poses (B, T_o, 3), ego_map (B, 4, S, S) of the current frame
        (read only with ``clearance_input``; None is allowed without it) -> o_t (B, T_o * D + M)."""
        cfg = self.config
        n_obs = cfg.n_obs_steps
        if cond.shape[1] != n_obs or poses.shape[1] != n_obs:
            raise ValueError(
                f"expected {n_obs} embeddings and poses per sample, got {cond.shape[1]} and {poses.shape[1]}"
            )
        parts = [rearrange(cond, "b t d -> b (t d)")]
        if cfg.motion_input:
            parts.append(ego_motion(poses, cfg.motion_scale_px))
        if cfg.clearance_input:
            if ego_map is None:
                raise ValueError(f"MattDiff: clearance_input needs the current frame's {OBS_EGO_MAP}")
            parts.append(clearance_scan(ego_map, cfg.clearance_sectors, cfg.clearance_range_cells))
        return torch.cat(parts, dim=-1) if len(parts) > 1 else parts[0]

    def _prepare_global_conditioning(self, batch: dict[str, Tensor]) -> Tensor:
        """o_t from a batch of windows: (B, T_o * D + M)."""
        return self.global_conditioning(
            self.encode_observations(batch), batch[OBS_STATE], _current_map(batch)
        )

    def sample_trajectories(
        self,
        cond: Tensor,
        poses: Tensor,
        ego_map: Tensor | None = None,
        noise: Tensor | None = None,
        n_samples: int = 1,
        temperature: float | None = None,
    ) -> Tensor:
        """cond (B, T_o, D), poses (B, T_o, 3), ego_map (B, 4, S, S) of the current frame (needed with
        ``clearance_input``) -> world-frame action trajectories (B, S, horizon, 2) (normalised),
        S = ``n_samples`` independent draws in one batched denoising pass; ``noise`` (B * S, horizon, 2)
        fixes the draws (used as given); otherwise it is standard normal times ``temperature``
        (None = ``sample_temperature``)."""
        b = cond.shape[0]
        global_cond = self.global_conditioning(cond, poses, ego_map)  # (B, G)
        global_cond = repeat(global_cond, "b g -> (b s) g", s=n_samples)
        scale = self.config.sample_temperature if temperature is None else temperature
        if noise is None and scale != 1.0:  # at 1 LeRobot's sampler draws the noise itself
            shape = (b * n_samples, self.config.horizon, self.config.action_feature.shape[0])
            noise = scale * torch.randn(shape, dtype=cond.dtype, device=cond.device)
        sample = self.conditional_sample(b * n_samples, global_cond=global_cond, noise=noise)
        heading = repeat(poses[:, -1, 2], "b -> (b s)", s=n_samples)
        if self.config.egocentric_actions:
            sample = agent_to_world_vectors(sample, heading)  # (B * S, horizon, 2)
        return rearrange(sample, "(b s) h a -> b s h a", s=n_samples)

    def executed_slice(self, trajectories: Tensor) -> Tensor:
        """(..., horizon, 2) -> the T_a executed actions (..., T_a, 2) for steps t .. t+T_a-1."""
        start = self.config.n_obs_steps - 1
        return trajectories[..., start : start + self.config.n_action_steps, :]

    def generate_actions_from_embeddings(
        self,
        cond: Tensor,
        poses: Tensor,
        ego_map: Tensor | None = None,
        noise: Tensor | None = None,
    ) -> Tensor:
        """cond (B, T_o, D), poses (B, T_o, 3), ego_map (B, 4, S, S) of the current frame ->
        world-frame actions (B, T_a, 2) for steps t .. t+T_a-1 (normalised)."""
        trajectories = self.sample_trajectories(cond, poses, ego_map, noise=noise)
        return self.executed_slice(trajectories[:, 0])

    def generate_actions(self, batch: dict[str, Tensor], noise: Tensor | None = None) -> Tensor:
        """Windows (B, T_o, ...) -> world-frame actions (B, T_a, 2) (normalised)."""
        cond = self.encode_observations(batch)  # (B, T_o, D)
        return self.generate_actions_from_embeddings(cond, batch[OBS_STATE], _current_map(batch), noise=noise)

    def compute_loss(self, batch: dict[str, Tensor]) -> Tensor:
        if self.config.egocentric_actions:
            heading = batch[OBS_STATE][:, self.config.n_obs_steps - 1, 2]  # (B,) current frame
            batch = {**batch, ACTION: world_to_agent_vectors(batch[ACTION], heading)}
        if OBS_IMAGES not in batch and OBS_ENV_STATE not in batch:
            # Zero-width placeholder only to pass the parent's input assert; it is never read.
            batch = {**batch, OBS_ENV_STATE: batch[OBS_STATE][..., :0]}
        return super().compute_loss(batch)


class MattDiffPolicy(DiffusionPolicy):
    """Thin stateful wrapper (observation-embedding and action queues, and the momentum estimate of
    ``safe_identify_momentum``) around ``MattDiffModel``."""

    config_class = MattDiffConfig
    name = "matt_diff"

    def __init__(self, config: MattDiffConfig, **kwargs: object) -> None:
        # make_policy passes dataset_stats / dataset_meta: normalisation lives in the processors.
        require_package("diffusers", extra="diffusion")
        PreTrainedPolicy.__init__(self, config)
        config.validate_features()
        if config.safe_sampling and not config.safe_dynamics_known:
            meta = kwargs.get("dataset_meta")
            root = getattr(meta, "root", None)
            provenance = Path(root) / "meta" / "matt_build.json" if root is not None else None
            if provenance is not None and provenance.is_file():
                env_params = json.loads(provenance.read_text(encoding="utf-8")).get("env_params")
                if env_params:
                    config.set_safety_dynamics_from_provenance(env_params)
            config.safety_dynamics()  # a clear error naming the fields when they are still unknown
        self.config: MattDiffConfig = config
        # Per-policy counts of safe-sampling interventions since construction (never reset by reset()).
        self.safety_counters = SafetyCounters()
        self._queues: dict[str, deque] = {}
        self._momentum: MomentumEstimate | None = None
        # Same attribute name as the parent: state-dict prefix and get_optim_params keep working.
        self.diffusion: MattDiffModel = MattDiffModel(config)
        self.reset()

    def reset(self) -> None:
        """Clear the embedding and action queues and the momentum estimate; call on env.reset()."""
        self._queues = {
            OBS_MATT_MAP: deque(maxlen=self.config.n_obs_steps),
            OBS_MATT_TARGET: deque(maxlen=self.config.n_obs_steps),
            OBS_STATE: deque(maxlen=self.config.n_obs_steps),
            ACTION: deque(maxlen=self.config.n_action_steps),
        }
        if self.config.safe_sampling and self.config.safe_identify_momentum:
            dyn = self.config.safety_dynamics()
            self._momentum = MomentumEstimate(prior=dyn.momentum, max_step_px=dyn.max_step_px)

    def _as_window(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """Adds the T_o axis to single frames (B, ...) by repeating them, as at an episode start."""
        state = batch.get(OBS_STATE)
        if state is not None and state.ndim == 2:
            self.diffusion.check_batch(batch, with_time=False)
            t = self.config.n_obs_steps
            # Non-tensor entries (the "task" strings) pass unchanged.
            return {
                k: repeat(v, "b ... -> b t ...", t=t) if isinstance(v, Tensor) else v
                for k, v in batch.items()
            }
        return batch

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], noise: Tensor | None = None) -> Tensor:
        """Actions (B, T_a, 2) (normalised) from a window (B, T_o, ...) or single frames (B, ...).

        Pure function of ``batch`` (does not read or change the queues).
        """
        return self.diffusion.generate_actions(self._as_window(batch), noise=noise)

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], noise: Tensor | None = None) -> Tensor:
        """One action (B, 2) (normalised) from the current frame (B, ...); a new chunk every T_a calls."""
        self.diffusion.check_batch(batch, with_time=False)
        if self._momentum is not None:
            self._momentum.observe(batch[OBS_STATE][:, :2])
        z_map, z_target = self.diffusion.encode_frame_parts(batch)  # each frame encoded exactly once
        frame = {OBS_MATT_TARGET: z_target, OBS_STATE: batch[OBS_STATE]}
        if z_map is not None:
            frame[OBS_MATT_MAP] = z_map
        self._queues = populate_queues(self._queues, frame)
        if len(self._queues[ACTION]) == 0:
            maps = torch.stack(list(self._queues[OBS_MATT_MAP]), dim=1) if z_map is not None else None
            targets = torch.stack(list(self._queues[OBS_MATT_TARGET]), dim=1)  # (B, T_o, E_t)
            window = self.diffusion.fuse_window(maps, targets)  # (B, T_o, D)
            poses = torch.stack(list(self._queues[OBS_STATE]), dim=1)  # (B, T_o, 3)
            ego_map = batch.get(OBS_EGO_MAP)  # (B, 4, S, S) the current frame
            if self.config.safe_sampling:
                actions = self._safe_chunk(window, poses, batch[OBS_EGO_MAP], noise)
            else:
                actions = self.diffusion.generate_actions_from_embeddings(window, poses, ego_map, noise=noise)
            self._queues[ACTION].extend(actions.transpose(0, 1))
        action = self._queues[ACTION].popleft()
        if self._momentum is not None:
            self._momentum.executed(action)
        return action

    def _safe_chunk(self, window: Tensor, poses: Tensor, ego_map: Tensor, noise: Tensor | None) -> Tensor:
        """The executed chunk (B, T_a, 2) chosen among ``safe_n_candidates`` draws (one batched pass)."""
        cfg = self.config
        dyn = cfg.safety_dynamics()
        n = cfg.safe_n_candidates
        trajectories = self.diffusion.sample_trajectories(
            window, poses, ego_map, noise=noise, n_samples=n, temperature=cfg.safe_sample_temperature
        )
        candidates = self.diffusion.executed_slice(trajectories)  # (B, N, T_a, 2)
        # The agent's own velocity from the observed poses (zero at an episode start, T_o = 1).
        velocity = (
            poses[:, -1, :2] - poses[:, -2, :2] if poses.shape[1] > 1 else torch.zeros_like(poses[:, -1, :2])
        )
        momentum = self._momentum.momentum() if self._momentum is not None else None  # (B,)
        return select_chunk(
            candidates,
            poses[:, -1],
            velocity,
            ego_map,
            dyn,
            cfg.safe_comfort_px,
            self.safety_counters,
            momentum,
        )

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, None]:
        """Training loss (epsilon / sample MSE from LeRobot's diffusion) for a batch of windows."""
        return self.diffusion.compute_loss(batch), None

    def push_to_hub(self, repo_id: str, *, model_dir: str | Path | None = None, **kwargs: Any) -> str:
        """Publish the exported folder of this model with its own model card (``lerobot_matt.model_card``:
        evaluation results, training recipe, limitations), not LeRobot's upload of weights and config
        alone. ``model_dir`` (default ``config.pretrained_path``, which ``--policy.path`` sets) is the
        folder the policy was loaded from; the other arguments are LeRobot's ``push_to_hub``'s."""
        from lerobot_matt.model_card import push_model

        return push_model(self, repo_id, model_dir=model_dir or self.config.pretrained_path, **kwargs)
