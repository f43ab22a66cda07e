"""The delta timestamps ``lerobot-train`` requests for the MATT-Diff policy (paper T_o = 6, horizon 16)."""

from __future__ import annotations

from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.dataset_builders.features import FPS, OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

OBS_KEYS = (OBS_STATE, OBS_TARGETS, OBS_TARGET_MASK, OBS_EGO_MAP)


def training_delta_timestamps(
    n_obs_steps: int = 6, horizon: int = 16, fps: int = FPS
) -> dict[str, list[float]]:
    """Like diffusion's ``observation_delta_indices`` / ``action_delta_indices`` divided by fps: every
    ``observation.*`` key at steps ``1 - n_obs .. 0``, the action at ``1 - n_obs .. horizon - n_obs``."""
    deltas = {key: [i / fps for i in range(1 - n_obs_steps, 1)] for key in OBS_KEYS}
    deltas[ACTION] = [i / fps for i in range(1 - n_obs_steps, 1 - n_obs_steps + horizon)]
    return deltas
