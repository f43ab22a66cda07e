"""Observation keys and expected shapes of the MATT-Diff inputs (docs/CONTRACT.md).

The keys are the dataset builder's (one definition for writer and reader).
"""

from __future__ import annotations

from lerobot.utils.constants import OBS_STATE

from lerobot_matt.dataset_builders.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

STATE_DIM = 3  # x, y [px], theta [rad]
ACTION_DIM = 2  # dx, dy [px]

__all__ = ["ACTION_DIM", "OBS_EGO_MAP", "OBS_STATE", "OBS_TARGETS", "OBS_TARGET_MASK", "STATE_DIM"]
