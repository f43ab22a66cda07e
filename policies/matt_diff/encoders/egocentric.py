"""World-frame -> agent-frame transforms used inside the encoders (the paper's q(x, p)).

Conventions (docs/architecture.md): world pixels, image coordinates (x right, y down), heading ``theta`` in
radians measured from +x towards +y. The agent frame has +x along the heading, like the ego map, where
the heading points to +u (to the right).

Shapes: ``...`` is any batch prefix (e.g. ``N = B * T_o`` frames), ``K`` target slots.
"""

from __future__ import annotations

import torch
from einops import rearrange
from torch import Tensor

TARGET_FEATURE_DIM = 5  # mu_x, mu_y, S_xx, S_xy, S_yy (world frame, px / px^2)


def rotation_world_to_agent(theta: Tensor) -> Tensor:
    """theta (...,) -> R (..., 2, 2) with q = R @ (p - agent_xy)."""
    c, s = torch.cos(theta), torch.sin(theta)
    row0 = torch.stack([c, s], dim=-1)
    row1 = torch.stack([-s, c], dim=-1)
    return torch.stack([row0, row1], dim=-2)


def world_to_agent_points(points: Tensor, pose: Tensor) -> Tensor:
    """points (..., K, 2) world px, pose (..., 3) = (x, y, theta) -> (..., K, 2) agent-frame px."""
    rot = rotation_world_to_agent(pose[..., 2])  # (..., 2, 2)
    rel = points - pose[..., None, :2]  # (..., K, 2)
    return torch.einsum("...ij,...kj->...ki", rot, rel)


def world_to_agent_covariances(cov: Tensor, theta: Tensor) -> Tensor:
    """cov (..., K, 2, 2) world frame, theta (...,) -> R cov R^T (..., K, 2, 2) in the agent frame."""
    rot = rotation_world_to_agent(theta)[..., None, :, :]  # (..., 1, 2, 2)
    return rot @ cov @ rot.transpose(-1, -2)


def unpack_targets(targets: Tensor) -> tuple[Tensor, Tensor]:
    """targets (..., K, 5) -> mu (..., K, 2), cov (..., K, 2, 2) (symmetric)."""
    if targets.shape[-1] != TARGET_FEATURE_DIM:
        raise ValueError(
            f"targets must have last dimension {TARGET_FEATURE_DIM} (mu_x, mu_y, S_xx, S_xy, S_yy), "
            f"got shape {tuple(targets.shape)}"
        )
    mu = targets[..., 0:2]
    sxx, sxy, syy = targets[..., 2], targets[..., 3], targets[..., 4]
    cov = rearrange(torch.stack([sxx, sxy, sxy, syy], dim=-1), "... (i j) -> ... i j", i=2, j=2)
    return mu, cov


def world_to_agent_vectors(vectors: Tensor, theta: Tensor) -> Tensor:
    """vectors (B, T, 2) world frame (e.g. actions), theta (B,) -> (B, T, 2) in the agent frame."""
    return torch.einsum("bij,btj->bti", rotation_world_to_agent(theta), vectors)


def agent_to_world_vectors(vectors: Tensor, theta: Tensor) -> Tensor:
    """Inverse of ``world_to_agent_vectors``: (B, T, 2) agent frame -> world frame."""
    return torch.einsum("bji,btj->bti", rotation_world_to_agent(theta), vectors)


def ego_motion(poses: Tensor, scale_px: float) -> Tensor:
    """poses (B, T, 3) world frame, oldest first -> (B, 3 * (T - 1)): each earlier pose in the agent
    frame of the last one, (dx, dy) / ``scale_px`` and the wrapped heading difference [rad].

    The egocentric encoders see each frame in its own frame, so this is the only input from which the
    agent's own velocity (the momentum state of the dynamics) can be read.
    """
    current = poses[:, -1]  # (B, 3)
    earlier = poses[:, :-1]  # (B, T-1, 3)
    rel = world_to_agent_points(earlier[..., :2], current) / scale_px  # (B, T-1, 2)
    dtheta = torch.remainder(earlier[..., 2] - current[:, None, 2] + torch.pi, 2 * torch.pi) - torch.pi
    return rearrange(torch.cat([rel, dtheta[..., None]], dim=-1), "b t f -> b (t f)")
