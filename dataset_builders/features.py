"""The dataset's features (docs/dataset.md) and the lossless uint8 storage of the ego map.

The ego map is stored as a ``uint8`` array ``k`` with ``k / 255 == ego_map`` exactly: its three binary
channels are 0/1 and the env floors the visit channel to a multiple of 1/255 (``envs/world/ego_map.py``
computes ``float32(k) / float32(255)``), so nothing is lost. LeRobot returns the column as int64 (it builds
tensors from Python ints); :func:`decode_ego_map` turns it back into the env's float32 values bit for
bit and is what the policy's preprocessor applies (docs/dataset.md). docs/benchmarks.md has the
measurements behind choosing uint8 over float32 or PNG images.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from lerobot.utils.constants import ACTION, DONE, OBS_PREFIX, OBS_STATE, REWARD

FPS = 10
EGO_CHANNELS = 4
EGO_SIZE = 128
EGO_LEVELS = 255

OBS_TARGETS = f"{OBS_PREFIX}targets"
OBS_TARGET_MASK = f"{OBS_PREFIX}target_mask"
OBS_EGO_MAP = f"{OBS_PREFIX}ego_map"
# LeRobot's REWARD / DONE constants already carry the "next." prefix.
NEXT_REWARD = REWARD
NEXT_DONE = DONE

# Behaviour names written as the per-frame task string, keyed by expert name (docs/dataset.md).
EXPERT_TASKS: dict[str, str] = {
    "frontier": "frontier exploration",
    "uncertainty": "uncertainty-based hybrid",
    "time": "time-based hybrid",
}

_EGO_DTYPE = np.uint8
_DIVISOR = np.float32(EGO_LEVELS)


def dataset_features(n_slots: int) -> dict[str, dict[str, Any]]:
    """LeRobot feature spec of the expert dataset for ``n_slots`` target slots."""
    return {
        OBS_STATE: {"dtype": "float32", "shape": (3,), "names": ["x", "y", "theta"]},
        OBS_TARGETS: {"dtype": "float32", "shape": (n_slots, 5), "names": None},
        OBS_TARGET_MASK: {"dtype": "float32", "shape": (n_slots,), "names": None},
        OBS_EGO_MAP: {
            "dtype": "uint8",
            "shape": (EGO_CHANNELS, EGO_SIZE, EGO_SIZE),
            "names": ["channel", "height", "width"],
        },
        ACTION: {"dtype": "float32", "shape": (2,), "names": ["dx", "dy"]},
        NEXT_REWARD: {"dtype": "float32", "shape": (1,), "names": None},
        NEXT_DONE: {"dtype": "bool", "shape": (1,), "names": None},
    }


def encode_ego_map(ego: np.ndarray) -> np.ndarray:
    """float32 ego maps (..., 4, 128, 128) in [0, 1] on the 1/255 grid -> uint8, checked to be lossless."""
    ego = np.asarray(ego)
    if ego.dtype != np.float32:
        raise ValueError(f"ego map must be float32, got {ego.dtype}")
    codes = np.rint(ego * _DIVISOR)
    if codes.min(initial=0.0) < 0 or codes.max(initial=0.0) > EGO_LEVELS:
        raise ValueError("ego map values must lie in [0, 1]")
    encoded = codes.astype(_EGO_DTYPE)
    if not np.array_equal(decode_ego_map_np(encoded), ego):
        raise ValueError("ego map is not on the 1/255 grid: storing it as uint8 would lose information")
    return encoded


def decode_ego_map_np(codes: np.ndarray) -> np.ndarray:
    """uint8 (or integer) codes -> float32, the exact values of the env's observation."""
    return np.asarray(codes).astype(np.float32) / _DIVISOR


def decode_ego_map(codes: torch.Tensor) -> torch.Tensor:
    """Tensor version for the policy's preprocessor: integer codes -> float32 in [0, 1]; float input
    (an env observation at inference) is returned unchanged."""
    if codes.is_floating_point():
        return codes
    # float32 / float32 division, correctly rounded like the env's numpy float32 division.
    return codes.to(torch.float32) / float(EGO_LEVELS)
