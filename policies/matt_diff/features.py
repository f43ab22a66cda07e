"""The observation contract of the MATT policies (matt_diff, matt_bc): keys, expected shapes, validation.

The keys are the dataset builder's (one definition for writer and reader; docs/dataset.md).
``OBSERVATION_KEYS`` is the one key tuple; ``validate_observation_features`` checks a config's dataset/env
features against it and ``check_observation_batch`` checks a batch of tensors (keys, shapes, values),
both for every policy.

The value checks run where the policy receives the batch: LeRobot's preprocessor normalises only the
keys outside ``unnormalized_keys`` (none of the observations by default), so the policy still sees the
env's raw values, and a user's wrong input (NaN, 0..255 codes, degrees) is recognisable there.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
import torch
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor

from lerobot_matt.dataset_builders.features import EGO_LEVELS, OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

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
    "check_observation_values",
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
    unnormalized_keys: tuple[str, ...]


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
    check_observation_values(cfg, batch, owner)


# The env's heading bound (its observation_space, envs/tracking_env.py) in float32: theta is wrapped to
# [-pi, pi) in float64 and the float32 cast can round onto +-float32(pi), just outside +-pi.
_THETA_BOUND = float(np.float32(math.pi))


def _statistics(key: str, x: Tensor, ranged: bool) -> list[Tensor]:
    """0-d statistics of one observation: (min, max) of the whole tensor (NaN propagates through them, so
    they also decide finiteness: ``isfinite().all()`` costs ten times ``aminmax`` on an ego map), then,
    when ``ranged``, what the rest of its documented range is checked on."""
    if x.numel() == 0 or x.dtype == torch.bool:  # a bool mask is 0 / 1 and finite by construction
        return []
    stats = list(torch.aminmax(x))
    # select / narrow: a few microseconds less than indexing, on a check that runs every step.
    if ranged and key == OBS_STATE:
        stats += torch.aminmax(x.select(-1, 2))  # theta
    elif ranged and key == OBS_TARGETS:
        stats.append(x.narrow(-1, 2, 3)[..., ::2].amin())  # Sigma_xx, Sigma_yy
    elif ranged and key == OBS_TARGET_MASK:
        stats.append(((x != 0) & (x != 1)).any())
    return stats


def _range_problem(key: str, stats: list[float], codes: bool) -> str | None:
    """What is wrong with a raw observation's ``_statistics`` (finite ones), or None."""
    lo, hi, *extra = stats
    if key == OBS_STATE:
        theta_lo, theta_hi = extra
        if theta_lo < -_THETA_BOUND or theta_hi > _THETA_BOUND:
            span = f"[{theta_lo:g}, {theta_hi:g}]"
            return f"heading theta (column 2) spans {span}, outside [-pi, pi] rad (degrees?)"
    elif key == OBS_TARGETS:
        if extra[0] < 0:
            return f"has a negative variance (columns 2 and 4, Sigma_xx / Sigma_yy in px^2): min {extra[0]:g}"
    elif key == OBS_TARGET_MASK:
        if extra[0]:
            return f"holds values other than 0 and 1 (min {lo:g}, max {hi:g})"
    elif codes:
        if lo < 0 or hi > EGO_LEVELS:
            return f"integer codes have min {lo:g} and max {hi:g}, outside 0..{EGO_LEVELS}"
    elif lo < 0 or hi > 1:
        hint = (
            f"; these look like raw 0..{EGO_LEVELS} codes: divide them by {EGO_LEVELS} (integer code "
            "tensors are decoded by the policy)"
            if 1 < hi <= EGO_LEVELS
            else ""
        )
        return f"values have min {lo:g} and max {hi:g}, outside [0, 1]{hint}"
    return None


def check_observation_values(cfg: ObservationFields, batch: dict[str, Tensor], owner: str) -> None:
    """Raise ValueError (prefixed ``owner``) naming the key of a NaN / inf in any float observation, or of
    a raw observation outside the env's documented range: the ego map outside [0, 1] (or its integer codes
    outside 0..255), a target mask other than 0 / 1, a negative target variance, a heading outside
    [-pi, pi]. Ranges are checked only on the keys in ``cfg.unnormalized_keys`` (what the env gave)."""
    raw = set(cfg.unnormalized_keys)
    per_key = {k: _statistics(k, batch[k], k in raw) for k in _frame_shapes(cfg) if k in batch}
    flat = [v if v.dtype is torch.float32 else v.float() for stats in per_key.values() for v in stats]
    # One device-to-host copy for every statistic (a single sync on a GPU; float32 exists on every device,
    # and a float64 value beyond its range would be inf in the float32 network anyway).
    values = torch.stack(flat).tolist() if flat else []
    for key, stats in per_key.items():
        got, values = values[: len(stats)], values[len(stats) :]
        if not got:
            continue
        x = batch[key]
        if x.is_floating_point() and not (math.isfinite(got[0]) and math.isfinite(got[1])):
            n_nan, n_inf = int(torch.isnan(x).sum()), int(torch.isinf(x).sum())
            raise ValueError(
                f"{owner} batch '{key}' holds {n_nan} NaN and {n_inf} inf values; observations must be finite"
            )
        problem = _range_problem(key, got, codes=not x.is_floating_point()) if key in raw else None
        if problem is not None:
            raise ValueError(f"{owner} batch '{key}' {problem}")
