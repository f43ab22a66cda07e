"""Bad input: the expert still returns a valid action, counts the fallback by kind and logs it at DEBUG
(never a WARNING: on narrow plans fallbacks are routine and would bury the progress bar)."""

import logging

import numpy as np
import pytest

from lerobot_matt.dataset_builders.experts import ExpertParams, ExpertView, make_expert
from lerobot_matt.dataset_builders.experts.navigator import Navigator

from .conftest import FIXED_MARGIN

NAV_LOGGER = "lerobot_matt.dataset_builders.experts.navigator"


def _nav(make_grid, kind: str) -> Navigator:
    nav = Navigator(make_grid(kind), ExpertParams(), momentum=0.5)
    nav.reset(np.random.default_rng(0))
    return nav


def _valid_action(a: np.ndarray) -> None:
    assert a.shape == (2,) and np.isfinite(a).all() and np.abs(a).max() <= 10.0


def _fell_back(nav: Navigator, caplog, kind: str) -> None:
    assert nav.fallback_counts[kind] >= 1
    assert nav.n_fallbacks == sum(nav.fallback_counts.values())
    records = [r for r in caplog.records if f"({kind})" in r.getMessage()]
    assert records and all(r.levelno == logging.DEBUG for r in records)


@pytest.mark.parametrize(
    ("kind", "goal", "warning"),
    [
        ("rooms", (120.0, 20.0), "goal-snapped"),  # goal inside the wall
        ("rooms", (-50.0, 900.0), "goal-off-map"),
        ("rooms", (np.nan, 10.0), "goal-off-map"),
        ("split", (200.0, 80.0), "unreachable-goal"),  # disconnected region
    ],
)
def test_bad_goals_fall_back(make_grid, caplog, kind: str, goal: tuple, warning: str) -> None:
    nav = _nav(make_grid, kind)
    with caplog.at_level(logging.DEBUG, logger=NAV_LOGGER):
        a, status = nav.step(np.array([40.0, 80.0]), np.zeros(2), np.array(goal))
    _valid_action(a)
    assert not status.failed
    _fell_back(nav, caplog, warning)
    assert nav.path_goal is not None and nav.grid.is_valid(nav.level, nav.path_goal)


@pytest.mark.parametrize(
    ("start", "warning"),
    [
        ((9.0, 80.0), "start-relaxed"),  # closer to the wall than the footprint needs
        ((120.0, 20.0), "start-invalid"),  # inside the wall
        ((-30.0, 80.0), "start-off-map"),
    ],
)
def test_bad_starts_fall_back(make_grid, caplog, start: tuple, warning: str) -> None:
    nav = _nav(make_grid, "rooms")
    with caplog.at_level(logging.DEBUG, logger=NAV_LOGGER):
        a, _ = nav.step(np.array(start), np.zeros(2), np.array([200.0, 80.0]))
    _valid_action(a)
    _fell_back(nav, caplog, warning)


@pytest.mark.parametrize("fixed_margin", [False, True])
def test_narrow_gap_spawn_gets_out(make_env, fixed_margin: bool) -> None:
    """Agent spawned in a corridor narrower than the safety margin: it gets out without collisions
    (fixed margins: on a relaxed level; adaptive margin: the footprint grid holds the corridor)."""
    env = make_env("gap")
    env.reset(seed=0)
    ws = env.unwrapped.world_state
    from lerobot_matt.envs.world import reset_world

    env.unwrapped.world_state = ws = reset_world(
        env.occupancy, env.params, 0, robot_xy=(120.0, 80.0), robot_th=0.0
    )
    expert = make_expert("frontier", FIXED_MARGIN if fixed_margin else None)
    expert.reset(env.occupancy, env.params, np.random.default_rng(0))
    collisions = 0
    for _ in range(60):
        a = expert.act(ExpertView.from_world_state(ws))
        _valid_action(a)
        _, _, _, _, info = env.step(a)
        collisions += info["collided"]
    assert collisions == 0
    assert expert.nav is not None
    counts = expert.nav.fallback_counts
    assert (counts["relaxed-margin"] + counts["start-relaxed"] > 0) == fixed_margin
    assert abs(ws.pose[0] - 120.0) > 8.0  # it left the gap (the wall spans x = 116..124)


def test_failed_query_is_not_repeated_every_step(make_grid, caplog, monkeypatch) -> None:
    nav = _nav(make_grid, "rooms")
    planner = nav.planner(0)
    calls = []

    def failing_plan(start, goal, seed):
        calls.append(seed)
        return None

    monkeypatch.setattr(planner, "plan", failing_plan)
    start, goal = np.array([30.0, 30.0]), np.array([210.0, 30.0])  # wall in between: needs a search
    with caplog.at_level(logging.DEBUG, logger=NAV_LOGGER):
        for _ in range(5):
            a, status = nav.step(start, np.zeros(2), goal)
            _valid_action(a)
            assert status.failed
    assert len(calls) == 1
    _fell_back(nav, caplog, "plan-failed")
    for _ in range(ExpertParams().navigator.failed_goal_cooldown):
        nav.step(start, np.zeros(2), goal)
    assert len(calls) == 2  # retried after the cooldown
