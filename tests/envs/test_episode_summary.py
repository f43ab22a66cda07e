"""Success and per-episode metrics on the last step of a TrackingEnv episode."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import lerobot_matt  # noqa: F401  (registers the env id)
from lerobot_matt.envs.episode_summary import EPISODE_METRICS, is_success
from lerobot_matt.envs.tracking_env import TrackingEnv
from lerobot_matt.envs.world import OccupancyMap
from lerobot_matt.evaluation.episode_metrics import evaluate_record
from lerobot_matt.evaluation.evaluation_episode import run_evaluation_episode
from lerobot_matt.evaluation.methods import ExpertMethod

# A room whose diagonal (192 px) is inside the FoV range (200 px): turning in place sees all of it.
ROOM = {"width": 150, "height": 120, "border": 6}


def _circle(t: int) -> np.ndarray:
    # 1 px per step, heading turning 0.5 rad per step: the 1 rad FoV sweeps every direction.
    return 0.1 * np.array([math.cos(0.5 * t), math.sin(0.5 * t)], dtype=np.float32)


def _wall(t: int) -> np.ndarray:
    del t
    return np.array([1.0, 0.0], dtype=np.float32)


def _run(env: gym.Env, act: Callable[[int], np.ndarray], seed: int) -> list[dict[str, Any]]:
    env.reset(seed=seed)
    infos = []
    for t in range(10_000):
        _, _, terminated, truncated, info = env.step(act(t))
        infos.append(info)
        if terminated or truncated:
            return infos
    raise AssertionError("the episode did not end")


def test_the_rule() -> None:
    assert is_success(3, 3, collision_terminated=False, frozen=False)
    assert not is_success(2, 3, collision_terminated=False, frozen=False)
    assert not is_success(3, 3, collision_terminated=True, frozen=False)
    assert not is_success(3, 3, collision_terminated=False, frozen=True)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_finding_every_target_without_a_collision_succeeds_on_the_last_step(
    make_box_map: Callable[..., OccupancyMap], seed: int
) -> None:
    env = TrackingEnv(map=make_box_map(**ROOM), num_targets=2, max_episode_steps=30)
    infos = _run(env, _circle, seed)
    assert len(infos) == 30
    assert not any(info["is_success"] for info in infos[:-1])  # LeRobot counts *any* True step
    last = infos[-1]
    assert "episode_metrics" not in infos[-2]
    summary = last["episode_metrics"]
    assert list(summary) == list(EPISODE_METRICS)
    assert last["is_success"] is True and summary["is_success"] is True
    assert summary["targets_detected"] == summary["n_targets"] == 2
    assert summary["steps"] == 30 and not summary["collision_terminated"] and not summary["collision_freeze"]
    assert all(
        math.isfinite(summary[k])
        for k in ("nll_per_step", "entropy_per_step", "rmse_per_step_px", "explored_fraction")
    )


def test_a_collision_ending_fails(make_box_map: Callable[..., OccupancyMap]) -> None:
    env = TrackingEnv(map=make_box_map(**ROOM), num_targets=2, max_episode_steps=100)  # paper: terminate
    last = _run(env, _wall, seed=0)[-1]
    assert last["collided"] and last["is_success"] is False
    summary = last["episode_metrics"]
    assert summary["collision_terminated"] and summary["steps"] < 100


def test_ending_frozen_at_a_wall_fails(make_box_map: Callable[..., OccupancyMap]) -> None:
    env = TrackingEnv(map=make_box_map(**ROOM), preset="reference", num_targets=2, max_episode_steps=40)
    infos = _run(env, _wall, seed=0)
    summary = infos[-1]["episode_metrics"]
    assert len(infos) == 40 and summary["collision_freeze"] and not summary["collision_terminated"]
    assert summary["is_success"] is False


def test_behind_a_time_limit_the_metrics_are_one_call_away(make_box_map: Callable[..., OccupancyMap]) -> None:
    occ = make_box_map(**ROOM)
    wrapped = gym.make("lerobot_matt/Tracking-v0", map=occ, num_targets=2, max_episode_steps=30)
    infos = _run(wrapped, _circle, seed=1)
    assert len(infos) == 30 and "episode_metrics" not in infos[-1]  # TimeLimit truncated, the env did not
    own = _run(TrackingEnv(map=occ, num_targets=2, max_episode_steps=30), _circle, seed=1)
    assert wrapped.unwrapped.episode_metrics() == own[-1]["episode_metrics"]  # type: ignore[attr-defined]


def test_the_numbers_are_those_of_lerobot_matt_evaluate(make_box_map: Callable[..., OccupancyMap]) -> None:
    class LastInfo(gym.Wrapper):
        def step(self, action: Any) -> Any:
            out = self.env.step(action)
            self.info = out[-1]
            return out

    base = TrackingEnv(map=make_box_map(walls=((150, 0, 170, 200),)), num_targets=3, max_episode_steps=60)
    env = LastInfo(base)
    record = run_evaluation_episode(
        env, ExpertMethod("frontier"), method_name="frontier", seed=4, episode=0, max_steps=60
    )
    result = evaluate_record(record, base.params.kalman.sigma_bar_px)
    summary = env.info["episode_metrics"]
    assert record.n_steps == summary["steps"] == 60
    for key, name in (("nll", "nll_per_step"), ("entropy", "entropy_per_step"), ("rmse", "rmse_per_step_px")):
        assert summary[name] == pytest.approx(result.paper[key], rel=1e-9)
    assert summary["explored_fraction"] == pytest.approx(result.behaviour["explored_fraction"])
    assert summary["targets_detected"] == result.behaviour["targets_ever_detected"]
    assert summary["collision_freeze"] == bool(result.behaviour["collision_freeze"])
    assert summary["collision_terminated"] == bool(result.behaviour["collision_terminated"])
