"""Behavioural properties of the three experts on a small, fast subset (procedural maps, short runs).

The full acceptance figures (20 seeds x 5 maps, 1000 steps) come from ``lerobot-matt perf experts``.
"""

from __future__ import annotations

import pickle
import types

import numpy as np
import pytest

from lerobot_matt.dataset_builders.experts import EXPLORE, TRACK, ExpertView, make_expert
from lerobot_matt.dataset_builders.experts.expert_episode import run_expert_episode
from lerobot_matt.dataset_builders.experts.expert_view import ExpertView as _View

MAP = "small:1"  # a ~550 x 550 px procedural floor plan
SEEDS = (0, 1)
STEPS = 400


@pytest.fixture(scope="module")
def episodes():
    """Run every expert on the same seeds once for the whole module (the expensive part)."""
    from lerobot_matt.dataset_builders.experts.expert_episode import WorldEnv
    from lerobot_matt.envs.world import AgentParams, FloorPlanParams, WorldParams, generate_floor_plan

    occ = generate_floor_plan(np.random.default_rng(1), FloorPlanParams(min_side=500, max_side=600))
    env = WorldEnv(occ, WorldParams(agent=AgentParams(momentum=0.5, heading_smoothing=0.3)))
    out = {}
    for name in ("frontier", "uncertainty", "time"):
        expert = make_expert(name)
        out[name] = [run_expert_episode(expert, env, s, STEPS, MAP) for s in SEEDS]
    return out


def test_zero_collisions(episodes) -> None:
    for name, stats in episodes.items():
        assert sum(s.collisions for s in stats) == 0, name


def test_frontier_explores_more_than_the_hybrids(episodes) -> None:
    cov = {n: np.mean([s.coverage for s in st]) for n, st in episodes.items()}
    assert cov["frontier"] >= 0.85
    assert cov["frontier"] > cov["uncertainty"] and cov["frontier"] > cov["time"]
    # the visited-area curve grows monotonically
    for s in episodes["frontier"]:
        assert all(b >= a for a, b in zip(s.coverage_curve[:-1], s.coverage_curve[1:], strict=True))


def test_time_hybrid_keeps_detected_targets_in_view(episodes) -> None:
    vis = [v for s in episodes["time"] for v in s.visible_80]
    assert vis, "no target was detected in the test episodes"
    assert np.mean(vis) >= 0.6
    frontier_vis = [v for s in episodes["frontier"] for v in s.visible_80]
    assert np.mean(vis) > np.mean(frontier_vis)


def test_uncertainty_hybrid_lowers_uncertainty_and_reacquires(episodes) -> None:
    u = np.mean([s.mean_sum_logdet for s in episodes["uncertainty"]])
    f = np.mean([s.mean_sum_logdet for s in episodes["frontier"]])
    assert u < f
    assert sum(s.redetections_20 for s in episodes["uncertainty"]) >= 1


def test_modes_differ(episodes) -> None:
    track = {n: np.mean([s.track_fraction for s in st]) for n, st in episodes.items()}
    assert track["frontier"] == 0.0
    assert 0.05 < track["uncertainty"] < 0.95 and 0.05 < track["time"] < 0.95


def test_decision_time_budget(episodes) -> None:
    # Generous bound for a shared CI box; the benchmark reports the real figure (target <= 2 ms).
    for name, stats in episodes.items():
        assert np.median([s.decision_ms for s in stats]) < 10.0, name


def test_same_seed_same_episode_bit_for_bit(make_env) -> None:
    def actions(expert_name: str) -> np.ndarray:
        env = make_env("small:2")
        env.reset(seed=3)
        expert = make_expert(expert_name)
        expert.reset(env.occupancy, env.params, np.random.default_rng(3))
        out = []
        for _ in range(120):
            a = expert.act(ExpertView.from_world_state(env.world_state))
            out.append(a)
            env.step(a)
        return np.asarray(out)

    for name in ("frontier", "time"):
        np.testing.assert_array_equal(actions(name), actions(name))


def test_fully_explored_keeps_moving_with_revisits(make_env) -> None:
    env = make_env("rooms")
    env.reset(seed=0)
    expert = make_expert("frontier")
    expert.reset(env.occupancy, env.params, np.random.default_rng(0))
    poses = []
    for _ in range(400):
        a = expert.act(ExpertView.from_world_state(env.world_state))
        _, _, _, _, info = env.step(a)
        assert not info["collided"]
        poses.append(env.world_state.pose[:2].copy())
    assert expert.explorer.fully_explored_step >= 0
    assert expert.explorer.goal_kind == "revisit"
    after = np.asarray(poses[expert.explorer.fully_explored_step :])
    assert after.shape[0] > 50
    path_len = np.linalg.norm(np.diff(after, axis=0), axis=1).sum()
    assert path_len > 2.0 * after.shape[0]  # > 2 px/step on average: no stalling


def test_actions_are_float32_in_bounds_and_mode_reported(make_env) -> None:
    env = make_env("small:2")
    env.reset(seed=1)
    expert = make_expert("uncertainty")
    expert.reset(env.occupancy, env.params, np.random.default_rng(1))
    for _ in range(30):
        a = expert.act(ExpertView.from_world_state(env.world_state))
        assert a.dtype == np.float32 and a.shape == (2,) and np.abs(a).max() <= 10.0
        assert expert.mode in (EXPLORE, TRACK)
        env.step(a)


def test_view_reads_no_ground_truth_and_is_read_only(make_env) -> None:
    env = make_env("small:2")
    env.reset(seed=1)
    ws = env.world_state
    fields = {f for f in _View.__dataclass_fields__}
    assert not fields & {"target_pos", "target_sigma"}
    public = {k: getattr(ws, k) for k in fields}
    view = ExpertView.from_world_state(types.SimpleNamespace(**public))  # no target_pos attribute at all
    with pytest.raises(ValueError):
        view.known[0, 0] = True
    expert = make_expert("time")
    expert.reset(env.occupancy, env.params, np.random.default_rng(1))
    assert expert.act(view).shape == (2,)


def test_expert_pickles_after_use(make_env) -> None:
    env = make_env("rooms")
    env.reset(seed=0)
    expert = make_expert("frontier")
    expert.reset(env.occupancy, env.params, np.random.default_rng(0))
    for _ in range(20):
        env.step(expert.act(ExpertView.from_world_state(env.world_state)))
    clone = pickle.loads(pickle.dumps(expert))
    clone.reset(env.occupancy, env.params, np.random.default_rng(0))
    env.reset(seed=0)
    assert clone.act(ExpertView.from_world_state(env.world_state)).shape == (2,)


@pytest.mark.parametrize("preset", ["paper", "reference"])
def test_runs_in_the_gym_env(preset: str) -> None:
    import gymnasium as gym

    import lerobot_matt  # noqa: F401  (registers the gym id)

    env = gym.make(
        "lerobot_matt/Tracking-v0",
        map="procedural:3",
        preset=preset,
        collision_mode="block",
        disable_env_checker=True,
    )
    stats = run_expert_episode(make_expert("time"), env, seed=4, steps=150, map_name="procedural:3")
    assert stats.steps == 150 and stats.collisions == 0
    assert stats.coverage > 0.05


@pytest.mark.parametrize("name", ["frontier", "uncertainty", "time"])
def test_labels_never_command_a_collision_under_recovery_noise(make_env, name: str) -> None:
    """The label is what a policy learns: from every state the DART noise reaches, including poses a
    few px from a wall, the expert's clean action must be a move the env accepts."""
    from lerobot_matt.dataset_builders.perturbation import RECOVERY, plan_episode
    from lerobot_matt.envs.world.agent import step_agent

    env = make_env("small:1", swept_collision=False)  # the reference dynamics the datasets use
    steps = 300
    noise = plan_episode(RECOVERY, 11, steps).noise * 2.0  # twice the recovery noise: more wall contacts
    env.reset(seed=11)
    expert = make_expert(name)
    expert.reset(env.occupancy, env.params, np.random.default_rng(11))
    agent, free = env.params.agent, env.occupancy.free
    near_wall = contacts = 0
    for t in range(steps):
        ws = env.world_state
        label = expert.act(ExpertView.from_world_state(ws))
        move = step_agent(ws.pose, ws.velocity, label * agent.max_step, free, agent)
        assert not move.collided, f"{name}: the label at step {t} moves into a wall"
        x, y = (round(float(v)) for v in ws.pose[:2])
        near_wall += bool(env.occupancy.dist[y, x] < 6.0)
        _, _, _, _, info = env.step(np.clip(label + noise[t], -1.0, 1.0))
        contacts += info["collided"]
    assert contacts > 0 and near_wall > 0, "the noise never pushed the agent to a wall: the test is void"
