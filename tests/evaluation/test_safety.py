"""The collision shield: a wall-bound policy never collides behind it, a safe one is left alone."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

from lerobot_matt.evaluation.env_factory import make_eval_env
from lerobot_matt.evaluation.evaluation_episode import run_evaluation_episode
from lerobot_matt.evaluation.methods import get_method_kind
from lerobot_matt.evaluation.safety import SafetyShield


class Straight:
    """Drives full speed in one direction: it hits a wall within a few dozen steps."""

    direction = np.array([1.0, 0.3], np.float32)

    def reset(self, seed: int) -> None:
        del seed

    def act(self, obs: dict[str, np.ndarray], env: gym.Env) -> np.ndarray:
        return self.direction


def test_shield_prevents_the_collision_freeze(make_tiny_map: Callable[[int], Path]) -> None:
    env = make_eval_env(str(make_tiny_map(1)), "reference", 150)
    plain = run_evaluation_episode(env, Straight(), method_name="plain", seed=3, episode=0, max_steps=150)
    assert plain.frozen.any(), "the unshielded straight driver must freeze at a wall"
    shield = SafetyShield(Straight())
    safe = run_evaluation_episode(env, shield, method_name="safe", seed=3, episode=0, max_steps=150)
    assert not safe.frozen.any() and safe.n_steps == 150 and shield.interventions > 0
    assert float(np.linalg.norm(np.diff(safe.pose[:, :2], axis=0), axis=1).sum()) > 100  # it keeps moving


def test_shield_passes_safe_actions_through(make_tiny_map: Callable[[int], Path]) -> None:
    env = make_eval_env(str(make_tiny_map(1)), "reference", 20)
    obs, _ = env.reset(seed=3)
    shield = SafetyShield(Straight())
    shield.reset(3)
    np.testing.assert_array_equal(shield.act(obs, env), Straight.direction)  # the spawn has clearance
    assert shield.interventions == 0


def test_shielded_kinds_are_registered() -> None:
    for name in ("matt_diff_shield", "bc_shield"):
        assert get_method_kind(name).needs_checkpoint


def test_a_frozen_agent_is_no_longer_queried(make_tiny_map: Callable[[int], Path]) -> None:
    class Counting(Straight):
        calls = 0

        def act(self, obs: dict[str, np.ndarray], env: gym.Env) -> np.ndarray:
            type(self).calls += 1
            return super().act(obs, env)

    env = make_eval_env(str(make_tiny_map(1)), "reference", 150)
    rec = run_evaluation_episode(env, Counting(), method_name="c", seed=3, episode=0, max_steps=150)
    freeze = int(np.argmax(rec.frozen))
    assert rec.frozen.any() and rec.n_steps == 150
    assert Counting.calls == freeze  # the colliding call was the last one
