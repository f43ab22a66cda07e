"""The observation contract of the MATT policies (matt_diff, matt_bc): keys, expected shapes, validation.

The keys are the dataset builder's (one definition for writer and reader; docs/dataset.md).
``OBSERVATION_KEYS`` is the one key tuple; ``validate_observation_features`` checks a config's dataset/env
features against it and ``check_observation_batch`` checks a batch of tensors, both for every policy.
"""

from __future__ import annotations

from typing import Protocol

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor

from lerobot_matt.dataset_builders.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

STATE_DIM = 3  # x, y [px], theta [rad]
TARGET_DIM = 5  # mu_x, mu_y, S_xx, S_xy, S_yy (world frame, px)
ACTION_DIM = 2  # dx, dy [px]

# Every observation a MATT policy reads, in this order; the ego map only with the map encoder.
OBSERVATION_KEYS = (OBS_STATE, OBS_TARGETS, OBS_TARGET_MASK, OBS_EGO_MAP)

__all__ = [
    "ACTION_DIM",
    "OBSERVATION_KEYS",
    "OBS_EGO_MAP",
    "OBS_STATE",
    "OBS_TARGETS",
    "OBS_TARGET_MASK",
    "STATE_DIM",
    "TARGET_DIM",
    "check_observation_batch",
    "observation_keys",
    "validate_observation_features",
]


class ObservationFields(Protocol):
    """The config fields the checks read."""

    input_features: dict[str, PolicyFeature] | None
    output_features: dict[str, PolicyFeature] | None
    use_map_encoder: bool
    map_channels: int
    map_size: int
    n_obs_steps: int


def observation_keys(use_map_encoder: bool) -> tuple[str, ...]:
    """The observation features a policy reads (the ego map only with the map encoder)."""
    return tuple(k for k in OBSERVATION_KEYS if use_map_encoder or k != OBS_EGO_MAP)


def _frame_shapes(cfg: ObservationFields) -> dict[str, str]:
    """Key -> shape of one frame as text, K = number of target slots."""
    shapes = {OBS_STATE: f"{STATE_DIM}", OBS_TARGETS: f"K, {TARGET_DIM}", OBS_TARGET_MASK: "K"}
    if cfg.use_map_encoder:
        shapes[OBS_EGO_MAP] = f"{cfg.map_channels}, {cfg.map_size}, {cfg.map_size}"
    return shapes


def expected_input_shapes(cfg: ObservationFields) -> dict[str, str]:
    """Feature key -> expected feature shape as text (K = number of target slots, taken from the data)."""
    return {k: f"({s},)" if "," not in s else f"({s})" for k, s in _frame_shapes(cfg).items()}


def validate_observation_features(cfg: ObservationFields, owner: str) -> None:
    """Raises ValueError (prefixed ``owner``) naming every missing or mis-shaped feature and its shape."""
    feats = cfg.input_features or {}
    targets = feats.get(OBS_TARGETS)
    n_slots = targets.shape[0] if targets is not None and len(targets.shape) == 2 else None
    problems = []
    for key, expected in expected_input_shapes(cfg).items():
        if key not in feats:
            problems.append(f"missing input feature '{key}' (expected shape {expected})")
            continue
        shape = tuple(feats[key].shape)
        if key == OBS_TARGETS:
            ok = len(shape) == 2 and shape[1] == TARGET_DIM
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


def check_observation_batch(
    cfg: ObservationFields, batch: dict[str, Tensor], with_time: bool, owner: str
) -> None:
    """Raise ValueError (prefixed ``owner``) naming a missing key or a wrong shape of a batch of frames
    (B, ...) or, ``with_time``, of windows (B, T_o, ...)."""
    lead = f"(B, T_o={cfg.n_obs_steps}, " if with_time else "(B, "
    for key, frame in _frame_shapes(cfg).items():
        expected = lead + frame + ")"
        if key not in batch:
            raise ValueError(f"{owner} batch is missing '{key}' (expected shape {expected})")
        got = tuple(batch[key].shape)
        want = [d.strip() for d in frame.split(",")]
        lead_dims = 2 if with_time else 1
        ok = len(got) == len(want) + lead_dims and all(
            w == "K" or int(w) == g for w, g in zip(want, got[lead_dims:], strict=True)
        )
        if ok and with_time:
            ok = got[1] == cfg.n_obs_steps
        if not ok:
            raise ValueError(f"{owner} batch '{key}' has shape {got}, expected {expected}")
    if batch[OBS_TARGETS].shape[:-1] != batch[OBS_TARGET_MASK].shape:
        raise ValueError(
            f"{owner} batch '{OBS_TARGETS}' {tuple(batch[OBS_TARGETS].shape)} and '{OBS_TARGET_MASK}' "
            f"{tuple(batch[OBS_TARGET_MASK].shape)} disagree on the slot axis"
        )
