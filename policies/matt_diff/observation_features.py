"""The observation features a MATT-Diff-style policy reads, their expected shapes, and their validation.

Shared by MattDiffConfig and MattBcConfig (same inputs); ``owner`` names the config in the messages.
"""

from __future__ import annotations

from typing import Protocol

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.policies.matt_diff.features import (
    ACTION_DIM,
    OBS_EGO_MAP,
    OBS_TARGET_MASK,
    OBS_TARGETS,
    STATE_DIM,
)


class FeatureFields(Protocol):
    """The config fields the feature check reads."""

    input_features: dict[str, PolicyFeature] | None
    output_features: dict[str, PolicyFeature] | None
    use_map_encoder: bool
    map_channels: int
    map_size: int


def observation_keys_of(cfg: FeatureFields) -> tuple[str, ...]:
    """The observation features the policy reads (the ego map only with the map encoder)."""
    keys = (OBS_STATE, OBS_TARGETS, OBS_TARGET_MASK)
    return (*keys, OBS_EGO_MAP) if cfg.use_map_encoder else keys


def expected_input_shapes_of(cfg: FeatureFields) -> dict[str, str]:
    """Feature key -> expected shape as text (K = number of target slots, taken from the data)."""
    shapes = {
        OBS_STATE: f"({STATE_DIM},)",
        OBS_TARGETS: "(K, 5)",
        OBS_TARGET_MASK: "(K,)",
    }
    if cfg.use_map_encoder:
        shapes[OBS_EGO_MAP] = str((cfg.map_channels, cfg.map_size, cfg.map_size))
    return shapes


def validate_observation_features(cfg: FeatureFields, owner: str) -> None:
    """Raises ValueError (prefixed ``owner``) naming every missing or mis-shaped feature and its shape."""
    feats = cfg.input_features or {}
    targets = feats.get(OBS_TARGETS)
    n_slots = targets.shape[0] if targets is not None and len(targets.shape) == 2 else None
    problems = []
    for key, expected in expected_input_shapes_of(cfg).items():
        if key not in feats:
            problems.append(f"missing input feature '{key}' (expected shape {expected})")
            continue
        shape = tuple(feats[key].shape)
        if key == OBS_TARGETS:
            ok = len(shape) == 2 and shape[1] == 5
        elif key == OBS_TARGET_MASK:
            ok = n_slots is not None and shape == (n_slots,)
            expected = expected if n_slots is None else f"({n_slots},) (K from '{OBS_TARGETS}')"
        else:
            ok = str(shape) == expected
        if not ok:
            problems.append(f"input feature '{key}' has shape {shape}, expected {expected}")
        elif feats[key].type is not FeatureType.STATE:
            problems.append(f"input feature '{key}' has type {feats[key].type}, expected STATE (an array)")
    action = (cfg.output_features or {}).get(ACTION)
    if action is None or tuple(action.shape) != (ACTION_DIM,):
        got = "missing" if action is None else f"shape {tuple(action.shape)}"
        problems.append(f"output feature '{ACTION}' is {got}, expected shape ({ACTION_DIM},)")
    if problems:
        raise ValueError(f"{owner}: the dataset/env features do not fit: " + "; ".join(problems))
