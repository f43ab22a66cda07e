"""``MattBcPolicy``: the paper's behaviour-cloning baseline as a LeRobot policy.

The observation encoding is the matt_diff ``FrameEncoder`` (map encoder + target encoder fused into c_t
per step); the T_o per-step embeddings are concatenated and a deterministic MLP head regresses a short
chunk of (normalised) actions with an MSE loss: the paper's L_BC = ||u_exp - pi(o_t)||^2.
The reference implementation's BC had no pose, no egocentric targets, a single frame and an MSE on raw
pixels, and collapsed to ~0 motion; this one sees what MATT-Diff sees.

Shapes: ``B`` batch, ``T = n_obs_steps``, ``H = horizon``, ``A = 2``, ``D = cond_dim``.
Training batch: ``observation.* (B, T, ...)``, ``action (B, H, A)`` starting at the current step,
``action_is_pad (B, H)``. ``predict_action_chunk`` returns (B, T_a, A), ``select_action`` (B, A); like
matt_diff, each frame is encoded once at inference and its embedding cached in the observation queue.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.policies.utils import populate_queues
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor, nn

from lerobot_matt.dataset_builders.features import decode_ego_map
from lerobot_matt.policies.matt_bc.configuration_matt_bc import MattBcConfig
from lerobot_matt.policies.matt_diff.encoders import FrameEncoder
from lerobot_matt.policies.matt_diff.features import (
    OBS_EGO_MAP,
    OBS_TARGET_MASK,
    OBS_TARGETS,
    check_observation_batch,
)

ACTION_PAD_KEY = f"{ACTION}_is_pad"
# Queue key of the cached per-frame embeddings c_t (internal; never a dataset or env key).
OBS_BC_COND = "observation.matt_bc_cond"


def _mlp(dims: tuple[int, ...]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(dims) - 1):
        layers.append(nn.Linear(dims[i], dims[i + 1]))
        if i < len(dims) - 2:
            layers.append(nn.GELU())
    return nn.Sequential(*layers)


class MattBcPolicy(PreTrainedPolicy):
    """Deterministic chunked BC over the matt_diff encoders (see the module docstring)."""

    config_class = MattBcConfig
    name = "matt_bc"

    def __init__(self, config: MattBcConfig, **kwargs: Any) -> None:
        # make_policy passes dataset_stats / dataset_meta; normalisation lives in the processors.
        super().__init__(config)
        config.validate_features()
        self.config: MattBcConfig = config
        frame_cfg = config.frame_encoder_config()
        self.frame_encoder = FrameEncoder(frame_cfg)
        action_dim = config.action_dim
        step_dim = frame_cfg.cond_dim + (2 if config.heading_input else 0)
        self.head = _mlp(
            (config.n_obs_steps * step_dim, *config.head_hidden_dims, config.horizon * action_dim)
        )
        self._queues: dict[str, deque[Tensor]] = {}
        self.reset()

    # ---- LeRobot API -------------------------------------------------------------------------------

    def get_optim_params(self) -> Any:
        return self.parameters()

    def reset(self) -> None:
        """Clear the embedding history and the pending actions; call at every env reset."""
        self._queues = {
            OBS_BC_COND: deque(maxlen=self.config.n_obs_steps),
            ACTION: deque(maxlen=self.config.n_action_steps),
        }

    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict[str, Any]]:
        """MSE between the predicted and the expert chunk (normalised units), padded steps excluded.

        ``reduction="none"`` returns the per-sample loss (B,) (LeRobot's sample weighting uses it).
        """
        if reduction not in ("mean", "none"):
            raise ValueError(f"reduction must be 'mean' or 'none', got {reduction!r}")
        if ACTION not in batch:
            raise ValueError(f"MattBc training batch is missing '{ACTION}'; has {sorted(batch)}")
        target = batch[ACTION]
        horizon = self.config.horizon
        if target.ndim != 3 or target.shape[1] != horizon or target.shape[2] != self.config.action_dim:
            raise ValueError(
                f"MattBc batch '{ACTION}' has shape {tuple(target.shape)}, expected "
                f"(B, horizon={horizon}, {self.config.action_dim}) (use this config's delta timestamps)"
            )
        pred = self._head(self._encode_window(batch))
        err = (pred - target).pow(2)  # (B, H, A)
        if ACTION_PAD_KEY in batch:
            valid = (~batch[ACTION_PAD_KEY].bool()).unsqueeze(-1).to(err.dtype)  # (B, H, 1)
        else:
            valid = torch.ones_like(err[..., :1])
        per_sample = (err * valid).sum(dim=(1, 2)) / (valid.sum(dim=(1, 2)) * err.shape[-1]).clamp_min(1.0)
        if reduction == "none":
            return per_sample, {}
        loss = per_sample.mean()
        return loss, {"mse": float(loss.detach())}

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """Actions (B, n_action_steps, 2) (normalised) from a window (B, T_o, ...) or single frames (B, ...).

        Single frames are repeated over the history, as at an episode start. Pure function of ``batch``
        (does not read or change the queues).
        """
        if batch.get(OBS_STATE) is not None and batch[OBS_STATE].ndim == 2:
            self._check(batch, with_time=False)
            cond = self.encode_frames(batch)  # (B, D)
            window = cond.unsqueeze(1).expand(-1, self.config.n_obs_steps, -1)
        else:
            window = self._encode_window(batch)
        return self._head(window)[:, : self.config.n_action_steps]

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """One action (B, 2) (normalised) from the current frame (B, ...); a new chunk every T_a calls."""
        self._check(batch, with_time=False)
        cond = self.encode_frames(batch)  # each frame is encoded exactly once
        self._queues = populate_queues(self._queues, {OBS_BC_COND: cond})
        if not self._queues[ACTION]:
            window = torch.stack(list(self._queues[OBS_BC_COND]), dim=1)  # (B, T_o, D)
            chunk = self._head(window)[:, : self.config.n_action_steps]
            self._queues[ACTION].extend(chunk.transpose(0, 1))
        return self._queues[ACTION].popleft()

    # ---- internals ---------------------------------------------------------------------------------

    def _check(self, batch: dict[str, Tensor], with_time: bool) -> None:
        """Raise ValueError naming a missing key or a wrong shape (``with_time``: (B, T_o, ...))."""
        check_observation_batch(self.config, batch, with_time, owner="MattBc")

    def encode_frames(self, batch: dict[str, Tensor]) -> Tensor:
        """Single frames: state (N, 3), targets (N, K, 5), mask (N, K), ego_map (N, 4, S, S) -> c (N, D)
        (D = cond_dim, + 2 with ``heading_input``)."""
        # The dataset stores the ego map as uint8 codes (LeRobot hands them over as int64); the env gives
        # float32. decode_ego_map maps codes to the env's exact values and passes floats through.
        ego = decode_ego_map(batch[OBS_EGO_MAP]) if self.config.use_map_encoder else None
        pose = batch[OBS_STATE]
        cond = self.frame_encoder(ego, batch[OBS_TARGETS], batch[OBS_TARGET_MASK], pose)
        if self.config.heading_input:
            theta = pose[:, 2:3]
            cond = torch.cat([cond, torch.cos(theta), torch.sin(theta)], dim=-1)
        return cond

    def _encode_window(self, batch: dict[str, Tensor]) -> Tensor:
        """Windows (B, T_o, ...) -> per-step embeddings (B, T_o, D)."""
        self._check(batch, with_time=True)
        b = batch[OBS_STATE].shape[0]
        flat = {k: batch[k].flatten(0, 1) for k in self.config.observation_keys}
        return self.encode_frames(flat).unflatten(0, (b, self.config.n_obs_steps))

    def _head(self, window: Tensor) -> Tensor:
        """(B, T_o, D) -> (B, horizon, 2)."""
        out = self.head(window.flatten(1))
        return out.unflatten(1, (self.config.horizon, self.config.action_dim))
