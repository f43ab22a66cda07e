"""Target encoder: per-slot egocentric belief features -> MLP -> transformer encoder with a key-padding
mask for undetected slots -> masked mean pooling (a learned vector when every slot is masked).

Shapes: ``N`` frames, ``K`` slots, ``F = SLOT_FEATURE_DIM``, ``E`` embedding width.
``TargetEncoder(cfg)(targets (N, K, 5), mask (N, K), pose (N, 3)) -> (N, E)``; ``targets`` and ``pose``
are world frame (docs/env.md), ``mask`` is 1 for slots in the detected set I^(D).
Permutation-invariant over the K slots (no slot positions are used).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor, nn

from lerobot_matt.envs.world import validation as check
from lerobot_matt.policies.matt_diff.encoders.egocentric import (
    unpack_targets,
    world_to_agent_covariances,
    world_to_agent_points,
)

SLOT_FEATURE_DIM = 6  # q_x, q_y, S~_xx, S~_xy, S~_yy, log det S / log det S_bar


@dataclass(frozen=True)
class TargetEncoderConfig:
    """Sizes and feature scales of the target encoder.

    dim: embedding width E. n_heads / n_layers / ff_dim / dropout: the transformer encoder (post-LN, ReLU).
    sigma_bar_px: the undetected prior Sigma_bar = sigma_bar_px^2 I (px). position_scale_px: the
    isotropic length dividing agent-frame positions (same in x and y).
    """

    dim: int = 256
    n_heads: int = 4
    n_layers: int = 2
    ff_dim: int = 1024
    dropout: float = 0.1
    sigma_bar_px: float = 250.0
    position_scale_px: float = 256.0

    def __post_init__(self) -> None:
        check.attention_sizes(self, "dim", "n_heads", "n_layers", "ff_dim")
        if self.sigma_bar_px <= 1.0:
            # log det Sigma_bar must be > 0 because it is the normaliser of the log-det feature.
            raise ValueError(f"TargetEncoderConfig.sigma_bar_px must be > 1, got {self.sigma_bar_px}")
        check.positive("TargetEncoderConfig", "position_scale_px", self.position_scale_px)


def target_slot_features(
    targets: Tensor, mask: Tensor, pose: Tensor, sigma_bar_px: float, position_scale_px: float
) -> Tensor:
    """The paper's slot feature in the agent frame. targets (N, K, 5), mask (N, K), pose (N, 3) -> (N, K, 6).

    Detected slots: (q(x, mu), Sigma); undetected slots: (q(x, 0), Sigma_bar), whatever the input holds.
    Positions are divided by ``position_scale_px`` and covariances by sigma_bar^2 (both isotropic; the
    reference normalised x and y by the map's width and height separately). The paper's normaliser
    log det Sigma_bar is kept as the last feature, log det Sigma / log det Sigma_bar (= 1 for Sigma_bar),
    because dividing px^2 covariances by it directly leaves values up to ~3e3.
    """
    mu, cov = unpack_targets(targets)  # (N, K, 2), (N, K, 2, 2)
    detected = mask > 0.5
    eye = torch.eye(2, dtype=cov.dtype, device=cov.device)
    sigma_bar = (sigma_bar_px**2) * eye
    mu = torch.where(detected[..., None], mu, torch.zeros_like(mu))
    cov = torch.where(detected[..., None, None], cov, sigma_bar.expand_as(cov))
    q = world_to_agent_points(mu, pose) / position_scale_px  # (N, K, 2)
    cov_ego = world_to_agent_covariances(cov, pose[..., 2]) / (sigma_bar_px**2)  # (N, K, 2, 2)
    logdet_bar = 2.0 * math.log(sigma_bar_px**2)
    # Clamp: a singular or slightly indefinite input must not produce NaN.
    det = (cov[..., 0, 0] * cov[..., 1, 1] - cov[..., 0, 1] * cov[..., 1, 0]).clamp_min(1e-6)
    logdet_ratio = torch.log(det) / logdet_bar  # (N, K)
    return torch.cat(
        [q, cov_ego[..., 0, 0:1], cov_ego[..., 0, 1:2], cov_ego[..., 1, 1:2], logdet_ratio[..., None]],
        dim=-1,
    )


class TargetEncoder(nn.Module):
    """Encodes the set of target beliefs. (targets (N, K, 5), mask (N, K), pose (N, 3)) -> (N, E)."""

    def __init__(self, config: TargetEncoderConfig) -> None:
        super().__init__()
        self.config = config
        e = config.dim
        self.slot_mlp = nn.Sequential(nn.Linear(SLOT_FEATURE_DIM, e), nn.ReLU(), nn.Linear(e, e), nn.ReLU())
        layer = nn.TransformerEncoderLayer(
            e, config.n_heads, config.ff_dim, config.dropout, activation="relu", batch_first=True
        )
        # No nested-tensor fast path: it changes padded outputs between train and eval mode.
        self.transformer = nn.TransformerEncoder(layer, config.n_layers, enable_nested_tensor=False)
        self.empty_set = nn.Parameter(torch.zeros(e))
        self.norm = nn.LayerNorm(e)

    def forward(self, targets: Tensor, mask: Tensor, pose: Tensor) -> Tensor:
        if targets.ndim != 3 or mask.shape != targets.shape[:2] or pose.shape != (targets.shape[0], 3):
            raise ValueError(
                "TargetEncoder expects targets (N, K, 5), mask (N, K), pose (N, 3); got "
                f"{tuple(targets.shape)}, {tuple(mask.shape)}, {tuple(pose.shape)}"
            )
        cfg = self.config
        feats = target_slot_features(targets, mask, pose, cfg.sigma_bar_px, cfg.position_scale_px)
        tokens = self.slot_mlp(feats)  # (N, K, E)
        valid = mask > 0.5  # (N, K)
        any_valid = valid.any(dim=1)  # (N,)
        # PyTorch attention returns NaN for a fully padded row: unmask slot 0 there; the row's output is
        # replaced by the learned empty-set vector below anyway.
        padding = ~valid
        padding[:, 0] &= any_valid
        encoded = self.transformer(tokens, src_key_padding_mask=padding)  # (N, K, E)
        weights = valid.to(encoded.dtype)[..., None]  # (N, K, 1)
        pooled = (encoded * weights).sum(dim=1) / weights.sum(dim=1).clamp_min(1.0)  # (N, E)
        pooled = torch.where(any_valid[:, None], pooled, self.empty_set.expand_as(pooled))
        return self.norm(pooled)
