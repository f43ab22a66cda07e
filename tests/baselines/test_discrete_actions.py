from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from lerobot_matt.baselines.discrete_actions import (
    ACTION_COMPONENTS,
    ACTION_TABLE,
    DiscreteActionWrapper,
    discrete_to_env_action,
    discrete_to_px,
    env_max_step_px,
)


def test_action_table_is_the_papers_sixteen_actions() -> None:
    assert ACTION_TABLE.shape == (16, 2) and ACTION_TABLE.dtype == np.float32
    assert set(ACTION_COMPONENTS) == {-10.0, -5.0, 5.0, 10.0}
    expected = {(vx, vy) for vx in ACTION_COMPONENTS for vy in ACTION_COMPONENTS}
    assert {tuple(map(float, row)) for row in ACTION_TABLE} == expected
    assert not np.any(np.all(ACTION_TABLE == 0, axis=1))  # no "stay" action, as in the reference
    with pytest.raises(ValueError):
        ACTION_TABLE[0, 0] = 1.0  # read-only


def test_index_mapping_and_bad_indices() -> None:
    assert discrete_to_px(0).tolist() == [-10.0, -10.0]
    assert discrete_to_px(np.int64(6)).tolist() == [-5.0, 5.0]
    assert discrete_to_px(15).tolist() == [10.0, 10.0]
    out = discrete_to_px(3)
    out[0] = 99.0  # a copy, the table is untouched
    assert ACTION_TABLE[3, 0] == -10.0
    assert discrete_to_env_action(6, 10.0).tolist() == [-0.5, 0.5]  # fraction of max_step
    assert discrete_to_env_action(15, 20.0).tolist() == [0.5, 0.5]
    with pytest.raises(ValueError, match="clipped"):
        discrete_to_env_action(0, 5.0)
    for bad in (-1, 16):
        with pytest.raises(ValueError, match="action index"):
            discrete_to_px(bad)


def test_wrapper_rejects_a_non_matching_action_space(make_env: Callable[..., gym.Env]) -> None:
    env = make_env()
    small = gym.wrappers.TransformAction(
        env, lambda a: a, action_space=spaces.Box(-4.0, 4.0, shape=(2,), dtype=np.float32)
    )
    with pytest.raises(ValueError, match="normalised"):
        DiscreteActionWrapper(small)


def test_wrapper_steps_like_the_continuous_env_and_keeps_its_reward(make_env: Callable[..., gym.Env]) -> None:
    wrapped = DiscreteActionWrapper(make_env())
    plain = make_env()
    assert wrapped.action_space == spaces.Discrete(16)
    max_step = env_max_step_px(plain)
    assert max_step == 10.0
    obs_w, _ = wrapped.reset(seed=11)
    obs_p, _ = plain.reset(seed=11)
    rng = np.random.default_rng(0)
    rewards = []
    for _ in range(60):
        index = int(rng.integers(16))
        obs_w, r_w, term_w, trunc_w, info = wrapped.step(index)
        obs_p, r_p, term_p, trunc_p, _ = plain.step(ACTION_TABLE[index] / max_step)
        assert r_w == r_p and term_w == term_p and trunc_w == trunc_p
        for key in obs_p:
            np.testing.assert_array_equal(obs_w[key], obs_p[key])
        # The paper's reward, -0.1 * sum over the detected set of log det Sigma, from the env's beliefs.
        cov = info["cov"][info["detected"]]
        expected = -0.1 * float(np.sum(np.log(np.linalg.det(cov)))) if len(cov) else 0.0
        assert r_w == pytest.approx(expected, rel=1e-9, abs=1e-12)
        rewards.append(r_w)
        if term_w or trunc_w:
            break
    assert any(r != 0.0 for r in rewards), "no detection in 60 steps: the reward check did not bite"
