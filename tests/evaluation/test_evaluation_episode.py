"""One episode: what is recorded, the same episode for every method, the never-detect prior."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from lerobot_matt.envs.world import metrics as M
from lerobot_matt.evaluation.env_factory import make_eval_env
from lerobot_matt.evaluation.evaluation_episode import run_evaluation_episode
from lerobot_matt.evaluation.methods import StationaryMethod


class RandomWalk:
    """A method with its own seeded randomness (stands in for any policy)."""

    def reset(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed + 1000)

    def act(self, obs: dict[str, np.ndarray], env: gym.Env) -> np.ndarray:
        return self.rng.uniform(-10, 10, 2).astype(np.float32)


@pytest.fixture
def tiny_env(make_tiny_map: Callable[[int], Path]) -> gym.Env:
    return make_eval_env(str(make_tiny_map(1)), "reference", 60)


def test_same_seed_same_targets_for_every_method(tiny_env: gym.Env) -> None:
    a = run_evaluation_episode(tiny_env, StationaryMethod(), method_name="a", seed=5, episode=0, max_steps=60)
    b = run_evaluation_episode(tiny_env, RandomWalk(), method_name="b", seed=5, episode=0, max_steps=60)
    np.testing.assert_array_equal(a.exists, b.exists)
    n = min(a.n_steps, b.n_steps) + 1
    np.testing.assert_array_equal(a.target_pos[:n], b.target_pos[:n])
    assert not np.array_equal(a.pose, b.pose[: a.pose.shape[0]])


def test_record_shapes_and_metrics_agree_with_env_info(tiny_env: gym.Env) -> None:
    rec = run_evaluation_episode(
        tiny_env, RandomWalk(), method_name="r", seed=2, episode=0, max_steps=60, snapshot_steps=(30,)
    )
    t = rec.n_steps + 1
    k = tiny_env.unwrapped.params.n_slots  # type: ignore[attr-defined]
    assert rec.mu.shape == (t, k, 2) and rec.cov.shape == (t, k, 2, 2) and rec.pose.shape == (t, 3)
    assert [s.step for s in rec.snapshots][:1] == [30]
    # Replay the same episode by hand: the env's info["metrics"] equals our recomputation from the record.
    method = RandomWalk()
    obs, info = tiny_env.reset(seed=2)
    method.reset(2)
    env_nll = [info["metrics"]["nll_per_step"]]
    for _ in range(rec.n_steps):
        obs, _, _, _, info = tiny_env.step(method.act(obs, tiny_env))
        env_nll.append(info["metrics"]["nll_per_step"])
    series = M.batch_step_metrics(rec.target_pos, rec.exists, rec.mu, rec.cov, rec.detected, 250.0)
    np.testing.assert_allclose(series.nll, env_nll, rtol=1e-12)


def test_never_detect_uses_the_env_prior(tiny_env: gym.Env) -> None:
    rec = run_evaluation_episode(
        tiny_env, StationaryMethod(), method_name="n", seed=8, episode=0, max_steps=60, prior_only=True
    )
    assert not rec.detected.any() and not rec.detected_now.any()
    # Empty slots are never updated by the env, so they hold exactly the prior that prior_only writes.
    raw = run_evaluation_episode(tiny_env, RandomWalk(), method_name="r", seed=8, episode=0, max_steps=60)
    empty = ~raw.exists[0]
    assert empty.any(), "pick a seed with fewer targets than slots"
    np.testing.assert_allclose(rec.cov[:, empty], raw.cov[: rec.cov.shape[0], empty])
    np.testing.assert_allclose(rec.mu[:, empty], raw.mu[: rec.mu.shape[0], empty])
    kal = tiny_env.unwrapped.params.kalman  # type: ignore[attr-defined]
    assert rec.cov[10, 0, 1, 1] == pytest.approx(kal.prior_cov[1] + 10 * kal.process_noise[1])
