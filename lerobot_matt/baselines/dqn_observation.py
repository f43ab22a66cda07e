"""Observation transform of the DQN baseline: the env's observation with a compact ego map.

A replay buffer stores every observation twice (``obs`` and ``next_obs``); the env's float32
``(4, 128, 128)`` ego map is 256 KiB, so the DQN keeps it as uint8 (SB3 divides image spaces by 255 again)
average-pooled by ``ego_pool`` (2 -> 64 x 64 cells of 4 px, still covering the same 256 px window):
16 KiB per observation. The same function runs at training time (wrapper) and at evaluation time (the
loaded policy's ``act``), so both see identical inputs.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

OBS_KEYS: tuple[str, ...] = ("agent_pos", "targets", "target_mask", "ego_map")
EGO_MAP_KEY = "ego_map"


def pool_ego_map(ego_map: np.ndarray, ego_pool: int) -> np.ndarray:
    """``(C, H, W)`` float in [0, 1] -> ``(C, H // p, W // p)`` uint8 (p x p mean, then rounded x 255)."""
    if ego_map.ndim != 3:
        raise ValueError(f"ego_map must be (C, H, W), got shape {ego_map.shape}")
    c, h, w = ego_map.shape
    if ego_pool < 1 or h % ego_pool or w % ego_pool:
        raise ValueError(f"ego_pool={ego_pool} must be >= 1 and divide the ego map size {h}x{w}")
    pooled = ego_map.reshape(c, h // ego_pool, ego_pool, w // ego_pool, ego_pool).mean(axis=(2, 4))
    return np.rint(np.clip(pooled, 0.0, 1.0) * 255.0).astype(np.uint8)


def dqn_observation(obs: dict[str, np.ndarray], ego_pool: int) -> dict[str, np.ndarray]:
    """The DQN's view of one env observation (missing keys raise ``KeyError`` naming them)."""
    missing = [k for k in OBS_KEYS if k not in obs]
    if missing:
        raise KeyError(f"observation lacks {missing}; has {sorted(obs)}")
    out = {k: np.asarray(obs[k], dtype=np.float32) for k in OBS_KEYS if k != EGO_MAP_KEY}
    out[EGO_MAP_KEY] = pool_ego_map(np.asarray(obs[EGO_MAP_KEY], dtype=np.float32), ego_pool)
    return out


def dqn_observation_space(env_space: spaces.Space, ego_pool: int) -> spaces.Dict:
    """The observation space matching :func:`dqn_observation` for an env observation space."""
    if not isinstance(env_space, spaces.Dict):
        raise ValueError(f"env observation space must be a Dict, got {env_space!r}")
    missing = [k for k in OBS_KEYS if k not in env_space.spaces]
    if missing:
        raise ValueError(f"env observation space lacks {missing}; has {sorted(env_space.spaces)}")
    sub: dict[str, spaces.Space] = {}
    for key in OBS_KEYS:
        space = env_space.spaces[key]
        if space.shape is None:
            raise ValueError(f"env observation space {key!r} has no shape: {space!r}")
        if key == EGO_MAP_KEY:
            c, h, w = space.shape
            if ego_pool < 1 or h % ego_pool or w % ego_pool:
                raise ValueError(f"ego_pool={ego_pool} must be >= 1 and divide the ego map size {h}x{w}")
            sub[key] = spaces.Box(0, 255, (c, h // ego_pool, w // ego_pool), dtype=np.uint8)
        else:
            sub[key] = spaces.Box(-np.inf, np.inf, space.shape, dtype=np.float32)
    return spaces.Dict(sub)


class DqnObservationWrapper(gym.ObservationWrapper):
    """Apply :func:`dqn_observation` to every observation (keeps only :data:`OBS_KEYS`)."""

    def __init__(self, env: gym.Env, ego_pool: int) -> None:
        super().__init__(env)
        self.ego_pool = ego_pool
        self.observation_space = dqn_observation_space(env.observation_space, ego_pool)

    def observation(self, observation: Any) -> dict[str, np.ndarray]:
        return dqn_observation(observation, self.ego_pool)
