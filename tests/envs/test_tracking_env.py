from __future__ import annotations

import math
import pickle
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lerobot_matt  # noqa: F401  (registers the env id)
from lerobot_matt.envs.tracking_env import TrackingEnv
from lerobot_matt.envs.world import FovParams, OccupancyMap, TargetParams, WorldParams

GYM_ID = "lerobot_matt/Tracking-v0"


def _rollout(env: gym.Env, seed: int, steps: int) -> list:
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append((obs, r, term, info["metrics"]))
        if term or trunc:
            break
    return out


def _equal(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b


def test_gym_make_and_observation_contract(small_plan) -> None:
    env = gym.make(GYM_ID, map="procedural:3", floor_plan=small_plan)
    obs, info = env.reset(seed=0)
    k = 6
    expected = {"agent_pos": (3,), "targets": (k, 5), "target_mask": (k,), "ego_map": (4, 128, 128)}
    assert {key: v.shape for key, v in obs.items()} == expected
    assert all(v.dtype == np.float32 for v in obs.values())
    assert env.observation_space.contains(obs)
    u = env.unwrapped
    assert u.world_state.pose.shape == (3,) and isinstance(u.occupancy, OccupancyMap)
    assert isinstance(u.params, WorldParams)
    np.testing.assert_allclose(obs["agent_pos"], u.world_state.pose.astype(np.float32))
    # Nothing detected at reset: every slot holds the undetected representation.
    np.testing.assert_array_equal(obs["target_mask"], np.zeros(k, np.float32))
    np.testing.assert_array_equal(obs["targets"], np.tile([0, 0, 250.0**2, 0, 250.0**2], (k, 1)))
    for key in (
        "metrics",
        "detected_now",
        "detected",
        "target_pos",
        "target_exists",
        "mu",
        "cov",
        "collided",
        "frozen",
        "explored_fraction",
        "is_success",
    ):
        assert key in info
    assert info["target_pos"].shape == (k, 2) and info["is_success"] is False
    n = u.world_state.n_targets
    np.testing.assert_array_equal(info["target_pos"][:n], u.world_state.target_pos)
    assert not info["target_pos"][n:].any() and info["target_exists"].sum() == n
    assert info["metrics"]["rmse_per_step_px"] is None  # nothing detected yet
    assert set(info["metrics"]) == {"rmse_per_step_px", "nll_per_step", "entropy_per_step", "n_detected"}
    assert isinstance(u.task, str) and isinstance(u.task_description, str)
    assert env.metadata["render_fps"] == 10
    env.close()


def test_detected_slots_carry_the_belief_and_the_reward(make_env, make_box_map) -> None:
    env = make_env(map=make_box_map(width=400, height=300), preset="reference", collision_mode="block")
    env.reset(seed=1, options={"robot_xy": (100.0, 150.0), "robot_th": 0.0, "targets_xy": [[160.0, 150.0]]})
    obs, reward, *_, info = env.step(np.zeros(2, np.float32))
    s = env.world_state
    assert s.detected[0] and obs["target_mask"][0] == 1.0 and obs["target_mask"][1:].sum() == 0
    c = s.cov[0]
    np.testing.assert_allclose(obs["targets"][0], [*s.mu[0], c[0, 0], c[0, 1], c[1, 1]], rtol=1e-6)
    assert reward == pytest.approx(-0.1 * math.log(np.linalg.det(c)))
    assert info["metrics"]["n_detected"] == 1 and info["detected_now"][0]


def test_check_env_passes_without_warnings(small_plan) -> None:
    env = gym.make(GYM_ID, map="procedural:3", floor_plan=small_plan, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    messages = [str(w.message) for w in caught]
    assert messages == [], messages
    env.close()


def test_same_seed_bit_identical_rollouts(make_env) -> None:
    a = _rollout(make_env(), seed=5, steps=80)
    b = _rollout(make_env(), seed=5, steps=80)
    assert _equal(a, b)
    c = _rollout(make_env(), seed=6, steps=80)
    assert not _equal(a[0], c[0])


def test_fresh_procedural_map_per_episode(small_plan) -> None:
    env = TrackingEnv(map="procedural", floor_plan=small_plan)
    env.reset(seed=1)
    m1 = env.occupancy.free
    env.reset(seed=2)
    m2 = env.occupancy.free
    env.reset(seed=1)
    assert not (m1.shape == m2.shape and np.array_equal(m1, m2))
    np.testing.assert_array_equal(env.occupancy.free, m1)


def test_env_pickles_mid_episode(make_env) -> None:
    env = make_env()
    env.reset(seed=2)
    for _ in range(10):
        env.step(np.array([0.3, 0.1], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(10):
        o1, r1, *_ = env.step(np.array([0.1, -0.2], np.float32))
        o2, r2, *_ = clone.step(np.array([0.1, -0.2], np.float32))
        assert _equal(o1, o2) and r1 == r2


@pytest.mark.parametrize("vector", ["sync", "async"])
def test_vector_envs(vector: str, small_plan) -> None:
    fns = [lambda: gym.make(GYM_ID, map="procedural:3", floor_plan=small_plan) for _ in range(2)]
    venv = gym.vector.SyncVectorEnv(fns) if vector == "sync" else gym.vector.AsyncVectorEnv(fns)
    try:
        obs, _ = venv.reset(seed=[0, 1])
        assert obs["ego_map"].shape == (2, 4, 128, 128)
        for _ in range(3):
            obs, rew, _term, _trunc, _ = venv.step(np.zeros((2, 2), np.float32))
        assert rew.shape == (2,) and obs["targets"].shape == (2, 6, 5)
    finally:
        venv.close()


def test_render_rgb_array(make_env) -> None:
    env = make_env(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([0.2, 0.2], np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (env.occupancy.height, env.occupancy.width, 3)
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) >= 4  # walls, unknown, explored/FoV, agent/targets
    assert make_env().render() is None


def test_reset_options_override_map_targets_and_spawns(make_env, make_box_map) -> None:
    env = make_env()
    box = make_box_map(width=300, height=250)
    obs, info = env.reset(seed=0, options={"map": box, "num_targets": 2})
    assert env.occupancy is box and env.world_state.n_targets == 2
    assert info["target_exists"].tolist() == [True, True, False, False, False, False]
    obs, _ = env.reset(
        seed=0,
        options={
            "map": box,
            "robot_xy": (150.0, 125.0),
            "robot_th": 1.0,
            "targets_xy": [[50.0, 50.0], [250.0, 200.0], [60.0, 200.0]],
        },
    )
    np.testing.assert_allclose(obs["agent_pos"], [150.0, 125.0, 1.0], rtol=1e-6)
    np.testing.assert_array_equal(env.world_state.target_pos, [[50, 50], [250, 200], [60, 200]])
    env.reset(seed=0)
    assert env.occupancy is not box  # the map override lasts one episode


def test_num_targets_and_truncation(make_env) -> None:
    env = make_env(num_targets=4, max_episode_steps=3, collision_mode="block")
    env.reset(seed=0)
    assert env.world_state.n_targets == 4
    results = [env.step(np.zeros(2, np.float32))[3] for _ in range(3)]
    assert results == [False, False, True]


@pytest.mark.parametrize("action", [[np.nan, 0.0], [0.0, np.inf], [1.0, 2.0, 3.0]])
def test_bad_actions(make_env, action) -> None:
    env = make_env()
    env.reset(seed=0)
    before = env.world_state.pose.copy()
    with pytest.raises(ValueError, match="action"):
        env.step(np.asarray(action, dtype=np.float32))
    np.testing.assert_array_equal(env.world_state.pose, before)


def test_bad_constructor_arguments(make_env, tmp_path: Path) -> None:
    (tmp_path / "corrupt.png").write_bytes(b"garbage")
    cases = [
        ({"map": str(tmp_path / "missing.png")}, "does not exist"),
        ({"map": str(tmp_path / "corrupt.png")}, "not a readable image"),
        ({"map": 42}, "map"),
        ({"num_targets": 7}, "n_slots"),
        ({"num_targets": (3, 8), "n_slots": 6}, "n_slots"),
        ({"n_slots": 2}, "n_slots"),
        ({"preset": "fast"}, "preset"),
        ({"collision_mode": "bounce"}, "collision_mode"),
        ({"render_mode": "human"}, "render_mode"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
        ({"params": "paper"}, "params"),
    ]
    for kwargs, match in cases:
        with pytest.raises(ValueError, match=match):
            make_env(**kwargs)
    with pytest.raises(ValueError, match="fov_rad"):
        WorldParams(fov=FovParams(fov_rad=0.0))
    with pytest.raises(ValueError, match="measurement_noise_std"):
        WorldParams(targets=TargetParams(measurement_noise_std=-0.05))


def test_bad_reset_leaves_the_env_untouched(make_env, make_box_map, tmp_path: Path) -> None:
    env = make_env()
    env.reset(seed=0)
    env.step(np.array([0.2, 0.0], np.float32))
    state, occ = env.world_state, env.occupancy
    no_free = np.zeros((50, 50), dtype=bool)
    no_free[20:23, 20:23] = True
    cases = [
        ({"map": str(tmp_path / "missing.png")}, "does not exist"),
        ({"map": OccupancyMap(free=no_free)}, "no room"),
        ({"num_targets": 9}, "num_targets"),
        ({"robot_xy": (-5.0, 3.0)}, "robot_xy"),
        ({"bogus": 1}, "bogus"),
    ]
    for options, match in cases:
        with pytest.raises(ValueError, match=match):
            env.reset(seed=1, options=options)
        assert env.world_state is state and env.occupancy is occ
    env.step(np.array([0.2, 0.0], np.float32))  # still usable
