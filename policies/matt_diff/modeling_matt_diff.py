"""MATT-Diff policy: LeRobot's diffusion policy (U-Net, noise scheduler, loss, sampling, queues) with the
observation encoding replaced by the MATT-Diff map and target encoders.

Tensor contract (B batch, T_o = ``config.n_obs_steps``, T_a = ``config.n_action_steps``, H = ``horizon``,
K slots, S ego-map side, D = ``config.cond_dim``):

* training batch: ``observation.state (B, T_o, 3)``, ``observation.targets (B, T_o, K, 5)``,
  ``observation.target_mask (B, T_o, K)``, ``observation.ego_map (B, T_o, 4, S, S)``,
  ``action (B, H, 2)`` (normalised), ``action_is_pad (B, H)``;
* per frame t: c_t = FrameEncoder(ego_map_t, targets_t, mask_t, pose_t) (B, D);
  o_t = [c_(t-T_o+1), ..., c_t] -> U-Net global conditioning (B, T_o * D);
* ``predict_action_chunk`` returns (B, T_a, 2) = actions for steps t .. t+T_a-1
  (the sampled trajectory covers t-T_o+1 .. t-T_o+H); ``select_action`` returns (B, 2).

At inference each frame is encoded once (in ``select_action``) and its embedding c_t is cached in the
policy's observation queue, so a new chunk reuses the embeddings of the previous T_o - 1 frames.
"""

from __future__ import annotations

from collections import deque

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
from lerobot_matt.policies.matt_diff.encoders.egocentric import agent_to_world_vectors, world_to_agent_vectors
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

# Queue key of the cached per-frame embeddings c_t (internal; never a dataset or env key).
OBS_MATT_COND = "observation.matt_diff_cond"


class MattDiffModel(DiffusionModel):
    """Stateless core: encoders + LeRobot's conditional U-Net and noise scheduler."""

    def __init__(self, config: MattDiffConfig) -> None:
        # Skip DiffusionModel.__init__ (it builds ResNet encoders and sizes the U-Net for them).
        nn.Module.__init__(self)
        self.config = config
        self.frame_encoder = FrameEncoder(config.frame_encoder_config())
        self.unet = DiffusionConditionalUnet1d(config, global_cond_dim=config.cond_dim * config.n_obs_steps)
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

    def _required_keys(self) -> tuple[str, ...]:
        keys = (OBS_STATE, OBS_TARGETS, OBS_TARGET_MASK)
        return (*keys, OBS_EGO_MAP) if self.config.use_map_encoder else keys

    def check_batch(self, batch: dict[str, Tensor], with_time: bool) -> None:
        """Raise ValueError naming a missing key or a wrong shape (``with_time``: (B, T_o, ...) tensors)."""
        cfg = self.config
        lead = f"(B, T_o={cfg.n_obs_steps}, " if with_time else "(B, "
        expected = {
            OBS_STATE: lead + "3)",
            OBS_TARGETS: lead + "K, 5)",
            OBS_TARGET_MASK: lead + "K)",
            OBS_EGO_MAP: lead + f"{cfg.map_channels}, {cfg.map_size}, {cfg.map_size})",
        }
        ndims = {OBS_STATE: 1, OBS_TARGETS: 2, OBS_TARGET_MASK: 1, OBS_EGO_MAP: 3}
        for key in self._required_keys():
            if key not in batch:
                raise ValueError(f"MattDiff batch is missing '{key}' (expected shape {expected[key]})")
            t = batch[key]
            ok = t.ndim == ndims[key] + 1 + int(with_time)
            if ok and with_time:
                ok = t.shape[1] == cfg.n_obs_steps
            if ok and key == OBS_EGO_MAP:
                ok = tuple(t.shape[-3:]) == (cfg.map_channels, cfg.map_size, cfg.map_size)
            if ok and key == OBS_STATE:
                ok = t.shape[-1] == 3
            if ok and key == OBS_TARGETS:
                ok = t.shape[-1] == 5
            if not ok:
                raise ValueError(
                    f"MattDiff batch '{key}' has shape {tuple(t.shape)}, expected {expected[key]}"
                )
        if batch[OBS_TARGETS].shape[:-1] != batch[OBS_TARGET_MASK].shape:
            raise ValueError(
                f"MattDiff batch '{OBS_TARGETS}' {tuple(batch[OBS_TARGETS].shape)} and '{OBS_TARGET_MASK}' "
                f"{tuple(batch[OBS_TARGET_MASK].shape)} disagree on the slot axis"
            )

    def encode_frames(self, batch: dict[str, Tensor]) -> Tensor:
        """Single frames (no time axis): state (N, 3), targets (N, K, 5), mask (N, K), ego_map (N, 4, S, S)
        -> c (N, D)."""
        ego_map = batch[OBS_EGO_MAP] if self.config.use_map_encoder else None
        return self.frame_encoder(ego_map, batch[OBS_TARGETS], batch[OBS_TARGET_MASK], batch[OBS_STATE])

    def encode_observations(self, batch: dict[str, Tensor]) -> Tensor:
        """Windows (B, T_o, ...) -> per-step embeddings (B, T_o, D)."""
        self.check_batch(batch, with_time=True)
        b = batch[OBS_STATE].shape[0]
        flat = {k: rearrange(batch[k], "b t ... -> (b t) ...") for k in self._required_keys()}
        return rearrange(self.encode_frames(flat), "(b t) d -> b t d", b=b)

    def _prepare_global_conditioning(self, batch: dict[str, Tensor]) -> Tensor:
        """o_t = [c_(t-T_o+1), ..., c_t] flattened: (B, T_o * D)."""
        return rearrange(self.encode_observations(batch), "b t d -> b (t d)")

    def generate_actions_from_embeddings(
        self, cond: Tensor, heading: Tensor, noise: Tensor | None = None
    ) -> Tensor:
        """cond (B, T_o, D), heading (B,) of the current frame -> world-frame actions (B, T_a, 2) for
        steps t .. t+T_a-1 (normalised)."""
        b, n_obs, _ = cond.shape
        if n_obs != self.config.n_obs_steps:
            raise ValueError(f"expected {self.config.n_obs_steps} embeddings per sample, got {n_obs}")
        sample = self.conditional_sample(b, global_cond=rearrange(cond, "b t d -> b (t d)"), noise=noise)
        if self.config.egocentric_actions:
            sample = agent_to_world_vectors(sample, heading)  # (B, horizon, 2)
        start = n_obs - 1
        return sample[:, start : start + self.config.n_action_steps]  # (B, T_a, 2)

    def generate_actions(self, batch: dict[str, Tensor], noise: Tensor | None = None) -> Tensor:
        """Windows (B, T_o, ...) -> world-frame actions (B, T_a, 2) (normalised)."""
        cond = self.encode_observations(batch)  # (B, T_o, D)
        return self.generate_actions_from_embeddings(cond, batch[OBS_STATE][:, -1, 2], noise=noise)

    def compute_loss(self, batch: dict[str, Tensor]) -> Tensor:
        if self.config.egocentric_actions:
            heading = batch[OBS_STATE][:, self.config.n_obs_steps - 1, 2]  # (B,) current frame
            batch = {**batch, ACTION: world_to_agent_vectors(batch[ACTION], heading)}
        if OBS_IMAGES not in batch and OBS_ENV_STATE not in batch:
            # Zero-width placeholder only to pass the parent's input assert; it is never read.
            batch = {**batch, OBS_ENV_STATE: batch[OBS_STATE][..., :0]}
        return super().compute_loss(batch)


class MattDiffPolicy(DiffusionPolicy):
    """Thin stateful wrapper (observation-embedding and action queues) around ``MattDiffModel``."""

    config_class = MattDiffConfig
    name = "matt_diff"

    def __init__(self, config: MattDiffConfig, **kwargs: object) -> None:
        # make_policy passes dataset_stats / dataset_meta: normalisation lives in the processors.
        require_package("diffusers", extra="diffusion")
        PreTrainedPolicy.__init__(self, config)
        config.validate_features()
        self.config: MattDiffConfig = config
        self._queues: dict[str, deque] = {}
        # Same attribute name as the parent: state-dict prefix and get_optim_params keep working.
        self.diffusion: MattDiffModel = MattDiffModel(config)
        self.reset()

    def reset(self) -> None:
        """Clear the embedding and action queues; call on env.reset()."""
        self._queues = {
            OBS_MATT_COND: deque(maxlen=self.config.n_obs_steps),
            ACTION: deque(maxlen=self.config.n_action_steps),
        }

    def _as_window(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """Adds the T_o axis to single frames (B, ...) by repeating them, as at an episode start."""
        state = batch.get(OBS_STATE)
        if state is not None and state.ndim == 2:
            self.diffusion.check_batch(batch, with_time=False)
            t = self.config.n_obs_steps
            return {k: repeat(v, "b ... -> b t ...", t=t) for k, v in batch.items() if isinstance(v, Tensor)}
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
        cond = self.diffusion.encode_frames(batch)  # (B, D), each frame encoded exactly once
        self._queues = populate_queues(self._queues, {OBS_MATT_COND: cond})
        if len(self._queues[ACTION]) == 0:
            window = torch.stack(list(self._queues[OBS_MATT_COND]), dim=1)  # (B, T_o, D)
            heading = batch[OBS_STATE][:, 2]  # (B,) the current frame's
            actions = self.diffusion.generate_actions_from_embeddings(window, heading, noise=noise)
            self._queues[ACTION].extend(actions.transpose(0, 1))
        return self._queues[ACTION].popleft()

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, None]:
        """Training loss (epsilon / sample MSE from LeRobot's diffusion) for a batch of windows."""
        return self.diffusion.compute_loss(batch), None
