import numpy as np
import pytest
import torch

from lerobot_matt.dataset_builders.features import decode_ego_map, decode_ego_map_np, encode_ego_map


def _env_levels() -> np.ndarray:
    # The env's formula (envs/world/ego_map.py): floor to an integer in float32, then float32 / 255.
    k = np.arange(256, dtype=np.float32)
    return np.divide(k, np.float32(255.0)).astype(np.float32)


def test_every_visit_level_round_trips_bit_for_bit() -> None:
    levels = _env_levels().reshape(1, 1, 16, 16).repeat(4, axis=0)
    codes = encode_ego_map(levels.astype(np.float32))
    assert codes.dtype == np.uint8
    np.testing.assert_array_equal(codes.reshape(4, -1)[0], np.arange(256))
    assert np.array_equal(decode_ego_map_np(codes), levels)
    as_int64 = torch.from_numpy(codes.astype(np.int64))  # what LeRobot returns for the column
    decoded = decode_ego_map(as_int64)
    assert decoded.dtype == torch.float32
    assert torch.equal(decoded, torch.from_numpy(levels))


def test_float_input_passes_through_unchanged() -> None:
    x = torch.rand(2, 4, 8, 8)
    assert decode_ego_map(x) is x


@pytest.mark.parametrize("bad", [np.float32(0.5) + np.float32(1e-3), np.float32(1.5), np.float32(-0.2)])
def test_values_off_the_grid_are_rejected(bad: np.float32) -> None:
    ego = np.zeros((4, 8, 8), dtype=np.float32)
    ego[2, 0, 0] = bad
    with pytest.raises(ValueError):
        encode_ego_map(ego)


def test_non_float32_is_rejected() -> None:
    with pytest.raises(ValueError, match="float32"):
        encode_ego_map(np.zeros((4, 8, 8), dtype=np.float64))


def test_feature_keys_are_lerobots_names() -> None:
    from lerobot.utils.constants import ACTION, DONE, OBS_STATE, REWARD

    from lerobot_matt.dataset_builders.features import dataset_features

    keys = set(dataset_features(6))
    assert {OBS_STATE, ACTION, REWARD, DONE} <= keys
    assert not any(k.startswith("next.next.") for k in keys), keys
