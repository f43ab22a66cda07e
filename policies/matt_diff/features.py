"""Observation keys and expected shapes of the MATT-Diff inputs (docs/CONTRACT.md)."""

from __future__ import annotations

from lerobot.utils.constants import OBS_PREFIX, OBS_STATE

OBS_TARGETS = OBS_PREFIX + "targets"  # (K, 5) mu_x, mu_y, S_xx, S_xy, S_yy, world frame
OBS_TARGET_MASK = OBS_PREFIX + "target_mask"  # (K,) 1.0 for slots in the detected set
OBS_EGO_MAP = OBS_PREFIX + "ego_map"  # (4, S, S) float in [0, 1], egocentric
STATE_DIM = 3  # x, y [px], theta [rad]
ACTION_DIM = 2  # dx, dy [px]

__all__ = ["ACTION_DIM", "OBS_EGO_MAP", "OBS_STATE", "OBS_TARGETS", "OBS_TARGET_MASK", "STATE_DIM"]
