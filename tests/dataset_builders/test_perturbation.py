"""Recovery data: DART noise (executed = label + noise, label = the expert's clean action), near-wall
starts, stop-label repair, and their provenance."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.perturbation import (
    RECOVERY,
    PerturbationConfig,
    colliding_labels,
    make_repairs_safe,
    near_wall_start,
    plan_episode,
    repair_stop_labels,
)
from lerobot_matt.dataset_builders.provenance import EPISODES_META, read_jsonl
from lerobot_matt.envs.world import OccupancyMap

from .conftest import load, replay_first_episode

STEPS = 15


def test_noise_is_seeded_correlated_and_sized() -> None:
    cfg = PerturbationConfig(action_noise_std=0.3, action_noise_correlation=0.8, noisy_episode_fraction=1.0)
    a = plan_episode(cfg, 123, 20000)
    b = plan_episode(cfg, 123, 20000)
    np.testing.assert_array_equal(a.noise, b.noise)
    assert not np.array_equal(a.noise, plan_episode(cfg, 124, 20000).noise)
    assert a.noisy and abs(a.noise.std() - 0.3) < 0.03
    lag1 = np.corrcoef(a.noise[1:, 0], a.noise[:-1, 0])[0, 1]
    assert abs(lag1 - 0.8) < 0.03
    clean = plan_episode(PerturbationConfig(), 123, 50)
    assert not clean.noisy and not clean.near_wall_start and not clean.noise.any()


def test_episode_fractions() -> None:
    plans = [plan_episode(RECOVERY, seed, 1) for seed in range(2000)]
    assert abs(np.mean([p.noisy for p in plans]) - RECOVERY.noisy_episode_fraction) < 0.05
    assert abs(np.mean([p.near_wall_start for p in plans]) - RECOVERY.near_wall_start_fraction) < 0.05


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("action_noise_std", -0.1),
        ("action_noise_correlation", 1.0),
        ("noisy_episode_fraction", 1.5),
        ("near_wall_start_fraction", -1),
        ("near_wall_max_px", float("nan")),
    ],
)
def test_bad_settings_name_the_field(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=f"PerturbationConfig.{field}"):
        PerturbationConfig(**{field: value})


def test_recovery_needs_block_collisions(make_config: Callable[..., BuildConfig]) -> None:
    with pytest.raises(ValueError, match="collision_mode='block'"):
        make_config(perturbation=RECOVERY, env_kwargs={"preset": "paper"})


def test_near_wall_start_is_near_a_wall_and_free() -> None:
    free = np.zeros((80, 80), dtype=bool)
    free[10:70, 10:70] = True
    occ = OccupancyMap(free=free)
    rng = np.random.default_rng(0)
    for _ in range(20):
        start = near_wall_start(occ.free, occ.dist, occ.largest_component, 5, 8.0, rng)
        assert start is not None
        (x, y), _ = start
        assert 3.0 < occ.dist[int(y), int(x)] <= 8.0
    assert near_wall_start(occ.free, occ.dist, np.zeros_like(free), 5, 8.0, rng) is None


def test_stop_labels_are_repaired_with_the_next_command() -> None:
    actions = np.array([[0.5, 0.0], [0.0, 0.0], [0.0, 0.0], [0.1, 0.2], [0.0, 0.0]], dtype=np.float32)
    fixed, repaired, trailing = repair_stop_labels(actions)
    np.testing.assert_array_equal(fixed[1], actions[3])
    np.testing.assert_array_equal(fixed[2], actions[3])
    assert (repaired, trailing) == (2, 1)
    # A slow approach (the time expert holds with ~0.005) is not a stop.
    slow = np.full((3, 2), 0.004, dtype=np.float32)
    assert repair_stop_labels(slow)[1:] == (0, 0)


def test_colliding_labels_counts_moves_into_a_wall() -> None:
    from lerobot_matt.envs.world import AgentParams

    free = np.ones((40, 40), dtype=bool)
    free[:, :6] = False  # a wall at x < 6
    agent = AgentParams(momentum=0.5, heading_smoothing=0.3, swept_collision=False)
    pose, vel = np.array([10.0, 20.0, np.pi]), np.array([-4.0, 0.0])  # 4 px clear, moving at the wall
    on, brake, away = np.array([-0.8, 0.0]), -vel / agent.max_step, np.array([0.5, 0.0])
    states = [(pose, vel)] * 3
    assert colliding_labels(states, np.stack([on, brake, away]), free, agent) == 1
    assert colliding_labels(states[:2], np.stack([brake, away]), free, agent) == 0


def test_dart_rollout_labels_clean_actions_at_the_reached_states(
    make_config: Callable[..., BuildConfig],
) -> None:
    from lerobot_matt.dataset_builders.builder import build_dataset

    perturbation = PerturbationConfig(
        action_noise_std=0.5,
        action_noise_correlation=0.5,
        noisy_episode_fraction=1.0,
        near_wall_start_fraction=1.0,
    )
    config = make_config(
        "dart",
        source="env",
        episodes=2,
        max_steps=STEPS,
        experts=("frontier",),
        perturbation=perturbation,
        env_kwargs={"preset": "reference", "collision_mode": "block"},
    )
    build_dataset(config, progress=False)
    ds = load(config.root)
    rows = read_jsonl(config.root / EPISODES_META)
    assert all(r["perturbation"]["noisy"] and r["perturbation"]["near_wall_start"] for r in rows)
    # Every stored label is a move the env accepts from its state, also next to a wall.
    assert [r["colliding_labels"] for r in rows] == [0, 0]
    # Replay episode 0: the env executes label + noise, and each label is what the expert says there.
    row = rows[0]
    noise = plan_episode(perturbation, row["episode_seed"], STEPS).noise
    env = replay_first_episode(
        ds, row, lambda t, obs, env, label: np.clip(label + noise[t], -1, 1).astype(np.float32)
    )
    start_xy = row["perturbation"]["start_xy_th"][0]
    assert env.unwrapped.occupancy.dist[int(start_xy[1]), int(start_xy[0])] <= perturbation.near_wall_max_px
    assert config.to_dict()["perturbation"] == perturbation.to_dict()
    assert BuildConfig.from_dict(config.to_dict()).perturbation == perturbation


def test_a_repaired_stop_label_that_would_collide_is_made_safe() -> None:
    from lerobot_matt.envs.world import AgentParams

    free = np.ones((40, 40), dtype=bool)
    free[:, :6] = False
    agent = AgentParams(momentum=0.5, heading_smoothing=0.3, swept_collision=False)
    pose, vel = np.array([10.0, 20.0, np.pi]), np.array([-4.0, 0.0])
    into = np.array([-0.8, 0.0], dtype=np.float32)  # the later command, copied onto this stop frame
    labels = np.stack([into, into])
    out = make_repairs_safe(labels, np.array([True, False]), [(pose, vel)] * 2, free, agent)
    assert colliding_labels([(pose, vel)], out[:1], free, agent) == 0
    assert np.linalg.norm(out[0]) > 0  # still a command, not a stop
    np.testing.assert_array_equal(out[1], into)  # an expert's own label is never changed
