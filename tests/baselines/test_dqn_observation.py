from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pytest

from lerobot_matt.baselines.dqn_observation import (
    DqnObservationWrapper,
    dqn_observation,
    pool_ego_map,
)


def test_pool_ego_map_is_the_block_mean_in_255_steps() -> None:
    rng = np.random.default_rng(0)
    ego = rng.random((4, 8, 8)).astype(np.float32)
    pooled = pool_ego_map(ego, 2)
    assert pooled.shape == (4, 4, 4) and pooled.dtype == np.uint8
    block = ego[1, 2:4, 4:6].mean()
    assert pooled[1, 1, 2] == int(np.rint(block * 255))
    np.testing.assert_array_equal(pool_ego_map(ego, 1), np.rint(ego * 255).astype(np.uint8))
    # Binary channels keep their extremes exactly.
    assert pool_ego_map(np.ones((4, 8, 8), np.float32), 4).min() == 255


@pytest.mark.parametrize("bad", [0, 3])
def test_pool_ego_map_rejects_bad_factors(bad: int) -> None:
    with pytest.raises(ValueError, match="ego_pool"):
        pool_ego_map(np.zeros((4, 8, 8), np.float32), bad)


def test_missing_keys_are_named() -> None:
    with pytest.raises(KeyError, match="target_mask"):
        dqn_observation(
            {"agent_pos": np.zeros(3), "targets": np.zeros((6, 5)), "ego_map": np.zeros((4, 8, 8))}, 2
        )


def test_wrapper_observations_lie_in_its_space(make_env: Callable[..., gym.Env]) -> None:
    env = DqnObservationWrapper(make_env(), ego_pool=2)
    assert env.observation_space["ego_map"].shape == (4, 64, 64)
    obs, _ = env.reset(seed=3)
    for _ in range(5):
        assert env.observation_space.contains(obs)
        obs, *_ = env.step(np.array([0.5, 0.5], np.float32))
    raw = env.unwrapped._observation()  # the same step's raw observation
    np.testing.assert_array_equal(obs["ego_map"], pool_ego_map(raw["ego_map"], 2))
    np.testing.assert_array_equal(obs["targets"], raw["targets"])
    with pytest.raises(ValueError, match="ego_pool"):
        DqnObservationWrapper(make_env(), ego_pool=3)
