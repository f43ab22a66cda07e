"""Test helpers shared by the matt_diff / matt_bc tests and the evaluation tests (tiny policies, windows)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from lerobot.utils.constants import ACTION

# Tiny encoder sizes (the fields both configs share) so that model tests run in well under a second each.
TINY_ENCODERS: dict[str, Any] = {
    "map_stem_channels": (8, 8, 8),
    "map_embed_dim": 16,
    "map_n_heads": 2,
    "map_n_layers": 1,
    "map_n_features": 8,
    "target_embed_dim": 16,
    "target_n_heads": 2,
    "target_ff_dim": 32,
    "cond_dim": 16,
}


def random_window(
    random_frame: Callable[[torch.Generator, int], dict[str, torch.Tensor]],
    n_obs_steps: int,
    horizon: int,
    batch: int,
    seed: int,
) -> dict[str, torch.Tensor]:
    """Training-style batch: every observation key (B, T_o, ...), action (B, H, 2), action_is_pad (B, H)."""
    gen = torch.Generator().manual_seed(seed)
    frames = [random_frame(gen, batch) for _ in range(n_obs_steps)]
    out = {k: torch.stack([f[k] for f in frames], dim=1) for k in frames[0]}
    out[ACTION] = torch.rand(batch, horizon, 2, generator=gen) * 2 - 1
    out["action_is_pad"] = torch.zeros(batch, horizon, dtype=torch.bool)
    return out
