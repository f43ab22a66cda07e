"""Bad observation values are refused with an error naming the key, for ``matt_diff`` and ``matt_bc``:
NaN / inf anywhere, and the env's documented ranges on the raw keys (ego map in [0, 1], 0/1 mask,
non-negative variances, heading in [-pi, pi]). The env's real observations pass, also through LeRobot's
own observation conversion and the shipped model's saved preprocessor."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import get_policy_class, make_pre_post_processors
from lerobot.utils.constants import OBS_STATE
from torch import Tensor

from lerobot_matt._registration import GYM_ID
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

from .conftest import POLICY_TYPES, make_frame_of, make_window_of, tiny_config

Batch = dict[str, Tensor]
MAP = "procedural-roomy:3"


def build(policy_type: str, **overrides: Any) -> Any:
    torch.manual_seed(0)
    return get_policy_class(policy_type)(tiny_config(policy_type, **overrides)).eval()


def _set(key: str, index: tuple[Any, ...], value: float) -> Callable[[Batch], None]:
    def mutate(batch: Batch) -> None:
        batch[key][index] = value

    return mutate


def _scale_ego_map(batch: Batch) -> None:
    batch[OBS_EGO_MAP] = batch[OBS_EGO_MAP] * 255.0


# (mutation of a single-frame batch (B, ...), error pattern); index 0 is the first sample.
BAD_FRAMES: dict[str, tuple[Callable[[Batch], None], str]] = {
    "nan_state": (_set(OBS_STATE, (0, 0), math.nan), rf"'{OBS_STATE}' holds 1 NaN and 0 inf"),
    "inf_targets": (_set(OBS_TARGETS, (1, 2, 0), math.inf), rf"'{OBS_TARGETS}' holds 0 NaN and 1 inf"),
    "nan_mask": (_set(OBS_TARGET_MASK, (0, 3), math.nan), rf"'{OBS_TARGET_MASK}' holds 1 NaN"),
    "nan_ego_map": (_set(OBS_EGO_MAP, (0, 2, 5, 7), math.nan), rf"'{OBS_EGO_MAP}' holds 1 NaN"),
    "inf_ego_map": (_set(OBS_EGO_MAP, (1, 0, 0, 0), -math.inf), rf"'{OBS_EGO_MAP}' holds 0 NaN and 1 inf"),
    "ego_map_codes": (
        _scale_ego_map,
        rf"'{OBS_EGO_MAP}' values have min 0 and max 255, outside \[0, 1\]; these look like raw 0..255 codes",
    ),
    "ego_map_negative": (_set(OBS_EGO_MAP, (0, 1, 3, 3), -0.25), r"min -0.25 and max 1, outside \[0, 1\]$"),
    "mask_not_binary": (_set(OBS_TARGET_MASK, (1, 0), 0.5), rf"'{OBS_TARGET_MASK}' holds values other than"),
    "negative_variance": (
        _set(OBS_TARGETS, (0, 1, 4), -3.0),
        rf"'{OBS_TARGETS}' has a negative variance .*: min -3",
    ),
    "heading_in_degrees": (_set(OBS_STATE, (0, 2), 90.0), rf"'{OBS_STATE}' heading theta .* \[-pi, pi\]"),
}


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
@pytest.mark.parametrize("case", sorted(BAD_FRAMES))
def test_bad_values_are_named_at_inference(policy_type: str, case: str) -> None:
    mutate, pattern = BAD_FRAMES[case]
    policy = build(policy_type)
    frame = make_frame_of(batch=2, seed=1)
    policy.select_action(dict(frame))  # the frame itself is fine
    mutate(frame)
    policy.reset()
    with pytest.raises(ValueError, match=pattern):
        policy.select_action(frame)
    with pytest.raises(ValueError, match=pattern):
        policy.predict_action_chunk(frame)


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_bad_values_are_named_in_training(policy_type: str) -> None:
    policy = build(policy_type).train()
    window = make_window_of(policy.config, batch=2, seed=2)
    # The dataset hands the ego map over as integer codes (int64), which the policy decodes itself.
    window[OBS_EGO_MAP] = (window[OBS_EGO_MAP] * 255).to(torch.int64)
    policy.forward(dict(window))
    window[OBS_EGO_MAP][0, 1, 0, 0, 0] = 256
    with pytest.raises(ValueError, match=rf"'{OBS_EGO_MAP}' integer codes have min 0 and max 256"):
        policy.forward(dict(window))
    window = make_window_of(policy.config, batch=2, seed=2)
    window[OBS_TARGETS][1, 0, 2, 1] = math.nan
    with pytest.raises(ValueError, match=rf"'{OBS_TARGETS}' holds 1 NaN"):
        policy.forward(window)


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_ranges_apply_to_raw_keys_only(policy_type: str) -> None:
    # A normalised key may take any value after normalisation; NaN and inf are refused all the same.
    policy = build(policy_type, unnormalized_keys=(OBS_TARGETS, OBS_TARGET_MASK, OBS_EGO_MAP))
    frame = make_frame_of(batch=1)
    frame[OBS_STATE][0, 2] = 90.0
    policy.select_action(dict(frame))
    frame[OBS_STATE][0, 0] = math.nan
    with pytest.raises(ValueError, match=rf"'{OBS_STATE}' holds 1 NaN"):
        policy.select_action(frame)


def _env_observations(n: int) -> list[dict[str, np.ndarray]]:
    """Real env observations: random actions on a roomy plan (its seed-2 episode detects a target)."""
    env = gym.make(GYM_ID, map=MAP, preset="reference")
    obs, _ = env.reset(seed=2)
    out = [obs]
    rng = np.random.default_rng(0)
    for _ in range(n - 1):
        obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append(obs)
        if term or trunc:
            obs, _ = env.reset()
    env.close()
    return out


def _lerobot_batch(obs: dict[str, np.ndarray]) -> dict[str, Any]:
    """What lerobot-eval (and ``lerobot-matt evaluate``) hand the preprocessor for one env observation."""
    return preprocess_observation({k: np.asarray(v)[None] for k, v in obs.items()})


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_real_env_observations_pass_and_uint8_codes_are_refused(policy_type: str) -> None:
    policy = build(policy_type)
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=None)
    observations = _env_observations(12)
    assert any(o["target_mask"].any() for o in observations)  # detected slots hold Kalman beliefs
    for obs in observations:
        policy.select_action(pre(_lerobot_batch(obs)))
    # A user passing the dataset's uint8 codes as the env's ego map: LeRobot makes them float 0..255.
    coded = {**observations[-1], "ego_map": np.rint(observations[-1]["ego_map"] * 255).astype(np.uint8)}
    with pytest.raises(ValueError, match=r"max 255, outside \[0, 1\]; these look like raw 0..255 codes"):
        policy.select_action(pre(_lerobot_batch(coded)))


def test_shipped_model_runs_on_real_observations() -> None:
    # The shipped checkpoint and its saved pipeline load unchanged (no new processor step) and act.
    from lerobot_matt.evaluation.learned import LeRobotPolicyMethod
    from lerobot_matt.pretrained import shipped_matt_diff

    method = LeRobotPolicyMethod("matt_diff", shipped_matt_diff(), "cpu")
    env = gym.make(GYM_ID, map=MAP, preset="reference")
    method.reset(0)
    for obs in _env_observations(4):
        action = method.act(obs, env)
        assert action.shape == (2,) and np.isfinite(action).all()
    bad = {**obs, "agent_pos": np.array([10.0, 20.0, math.nan], np.float32)}
    with pytest.raises(ValueError, match=rf"MattDiff batch '{OBS_STATE}' holds 1 NaN"):
        method.act(bad, env)
    env.close()
