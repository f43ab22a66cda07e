from collections.abc import Callable

import pytest
from lerobot.configs import FeatureType, PolicyFeature, PreTrainedConfig
from lerobot.policies.factory import get_policy_class
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.policies.matt_bc.configuration_matt_bc import MattBcConfig
from lerobot_matt.policies.matt_bc.modeling_matt_bc import MattBcPolicy
from lerobot_matt.policies.matt_bc.presets import preset_path
from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

Make = Callable[..., MattBcConfig]


def test_registered_and_found_by_convention() -> None:
    assert "matt_bc" in PreTrainedConfig.get_known_choices()
    assert get_policy_class("matt_bc") is MattBcPolicy
    assert MattBcConfig().type == "matt_bc"


def test_encoder_fields_mirror_matt_diff() -> None:
    bc, diff = MattBcConfig(), MattDiffConfig()
    assert bc.frame_encoder_config() == diff.frame_encoder_config()
    assert set(bc.unnormalized_keys) == set(diff.unnormalized_keys)


def test_delta_indices(make_config: Make) -> None:
    cfg = make_config(n_obs_steps=3, horizon=5, n_action_steps=2)
    assert cfg.observation_delta_indices == [-2, -1, 0]
    assert cfg.action_delta_indices == [0, 1, 2, 3, 4]  # from the current step on (no one-step lag)
    assert cfg.reward_delta_indices is None


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"n_obs_steps": 0}, "n_obs_steps"),
        ({"horizon": 2, "n_action_steps": 3}, "n_action_steps"),
        ({"head_hidden_dims": (16, 0)}, "head_hidden_dims"),
        ({"map_patch_sizes": (3, 2)}, "patch_sizes"),
        ({"target_embed_dim": 15}, "dim"),
        ({"optimizer_lr": 0.0}, "optimizer_lr"),
    ],
)
def test_bad_fields_raise_naming_them(make_config: Make, overrides: dict[str, object], field: str) -> None:
    with pytest.raises(ValueError, match=field):
        make_config(**overrides)


def test_missing_and_misshaped_features_are_named(make_config: Make) -> None:
    cfg = make_config()
    cfg.input_features = {k: v for k, v in cfg.input_features.items() if k != OBS_EGO_MAP}
    cfg.input_features[OBS_TARGET_MASK] = PolicyFeature(type=FeatureType.STATE, shape=(5,))
    with pytest.raises(ValueError) as err:
        cfg.validate_features()
    assert OBS_EGO_MAP in str(err.value) and OBS_TARGET_MASK in str(err.value)
    cfg = make_config(use_map_encoder=False)
    cfg.input_features = {k: v for k, v in cfg.input_features.items() if k != OBS_EGO_MAP}
    assert cfg.validate_features() is None  # the ablation needs no ego map
    assert OBS_EGO_MAP not in cfg.observation_keys
    cfg.output_features = {}
    with pytest.raises(ValueError, match=f"'{ACTION}' is missing"):
        cfg.validate_features()


def test_policy_init_validates_features(make_config: Make) -> None:
    cfg = make_config()
    cfg.input_features = {
        OBS_STATE: cfg.input_features[OBS_STATE],
        OBS_TARGETS: cfg.input_features[OBS_TARGETS],
    }
    with pytest.raises(ValueError, match=OBS_TARGET_MASK):
        MattBcPolicy(cfg)


def test_cpu_preset_matches_the_defaults() -> None:
    import json

    policy = json.loads(preset_path("cpu").read_text())["policy"]
    assert policy.pop("type") == "matt_bc"
    cfg = MattBcConfig()
    for key, value in policy.items():
        got = getattr(cfg, key)
        assert (list(got) if isinstance(got, tuple) else got) == value, key
