import re
from collections.abc import Callable

import pytest
from lerobot.configs import FeatureType, PolicyFeature, PreTrainedConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.features import (
    OBS_EGO_MAP,
    OBS_TARGET_MASK,
    OBS_TARGETS,
    OBSERVATION_KEYS,
)
from lerobot_matt.policies.matt_diff.presets import PRESET_NAMES, policy_kwargs, preset_path


def test_registered_under_matt_diff() -> None:
    assert PreTrainedConfig.get_choice_class("matt_diff") is MattDiffConfig
    assert MattDiffConfig().type == "matt_diff"


def test_delta_indices_follow_horizons(make_config: Callable[..., MattDiffConfig]) -> None:
    cfg = make_config(n_obs_steps=6, horizon=16, n_action_steps=4)
    assert cfg.observation_delta_indices == [-5, -4, -3, -2, -1, 0]
    assert cfg.action_delta_indices == list(range(-5, 11))


def test_valid_features_pass(make_config: Callable[..., MattDiffConfig]) -> None:
    cfg = make_config()
    assert cfg.validate_features() is None  # no ValueError
    assert cfg.observation_keys == OBSERVATION_KEYS
    assert set(cfg.observation_keys) == set(cfg.input_features)
    assert cfg.expected_input_shapes() == {
        OBS_STATE: "(3,)",
        OBS_TARGETS: "(K, 5)",
        OBS_TARGET_MASK: "(K,)",
        OBS_EGO_MAP: "(4, 128, 128)",
    }


@pytest.mark.parametrize(
    ("key", "expected"),
    [
        (OBS_STATE, "(3,)"),
        (OBS_TARGETS, "(K, 5)"),
        (OBS_TARGET_MASK, "(K,)"),
        (OBS_EGO_MAP, "(4, 128, 128)"),
    ],
)
def test_missing_feature_names_feature_and_shape(
    make_policy_features: Callable[..., dict],
    make_config: Callable[..., MattDiffConfig],
    key: str,
    expected: str,
) -> None:
    cfg = make_config(input_features=make_policy_features(drop=(key,)))
    with pytest.raises(
        ValueError, match=re.escape(f"missing input feature '{key}' (expected shape {expected}")
    ):
        cfg.validate_features()


@pytest.mark.parametrize(
    ("key", "shape", "expected"),
    [
        (OBS_STATE, (2,), "(3,)"),
        (OBS_TARGETS, (6, 4), "(K, 5)"),
        (OBS_TARGET_MASK, (5,), "(6,)"),
        (OBS_EGO_MAP, (4, 64, 64), "(4, 128, 128)"),
    ],
)
def test_wrong_shape_names_feature_and_shape(
    make_policy_features: Callable[..., dict],
    make_config: Callable[..., MattDiffConfig],
    key: str,
    shape: tuple,
    expected: str,
) -> None:
    feats = make_policy_features()
    feats[key] = PolicyFeature(type=FeatureType.STATE, shape=shape)
    with pytest.raises(ValueError, match=re.escape(f"'{key}' has shape {shape}, expected {expected}")):
        make_config(input_features=feats).validate_features()


def test_ablation_does_not_need_the_map(
    make_policy_features: Callable[..., dict], make_config: Callable[..., MattDiffConfig]
) -> None:
    cfg = make_config(
        input_features=make_policy_features(drop=(OBS_EGO_MAP,)), use_map_encoder=False, clearance_input=False
    )
    assert cfg.validate_features() is None  # no ValueError without the ego map feature
    assert OBS_EGO_MAP not in cfg.observation_keys
    assert OBS_EGO_MAP not in cfg.expected_input_shapes()
    assert cfg.frame_encoder_config().map_encoder is None
    # With the map encoder the same features are rejected, naming the ego map.
    with pytest.raises(ValueError, match=f"missing input feature '{OBS_EGO_MAP}'"):
        make_config(input_features=cfg.input_features).validate_features()


def test_wrong_action_shape(make_config: Callable[..., MattDiffConfig]) -> None:
    cfg = make_config(output_features={ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(3,))})
    with pytest.raises(ValueError, match=r"'action' is shape \(3,\), expected shape \(2,\)"):
        cfg.validate_features()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"n_action_steps": 16}, "n_action_steps"),
        ({"num_inference_steps": 1000}, "num_inference_steps"),
        ({"map_patch_sizes": (3, 2)}, "patch_sizes"),
        ({"sigma_bar_px": 0.5}, "sigma_bar_px"),
        ({"cond_dim": 0}, "cond_dim"),
        ({"noise_scheduler_type": "PNDM"}, "noise_scheduler_type"),
    ],
)
def test_config_validation(make_config: Callable[..., MattDiffConfig], kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        make_config(**kwargs)


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_presets_build_valid_configs(name: str) -> None:
    cfg = MattDiffConfig(**policy_kwargs(name))
    assert preset_path(name).is_file()
    if name == "paper":
        assert (cfg.n_obs_steps, cfg.horizon, cfg.n_action_steps) == (6, 16, 4)
        assert cfg.noise_scheduler_type == "DDPM" and cfg.num_train_timesteps == 1000
        assert (cfg.sample_temperature, cfg.safe_sample_temperature) == (1.0, 1.0)  # LeRobot's sampler


def test_cpu_preset_equals_the_defaults() -> None:
    # The recipe: lerobot-train --policy.type=matt_diff and --config_path=<the cpu preset> give one config.
    default, preset = MattDiffConfig(), policy_kwargs("cpu")
    assert {key: getattr(default, key) for key in preset} == preset
    assert preset["safe_sampling"] and preset["clearance_input"] and preset["safe_identify_momentum"]
