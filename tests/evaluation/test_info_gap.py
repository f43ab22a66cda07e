"""The information-gap measurement: the ego-crop test, the experts' recorded goals, the shares."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lerobot_matt.dataset_builders.experts import TRACK, ExpertView, make_expert
from lerobot_matt.envs.world import EgoMapParams
from lerobot_matt.envs.world.ego_map import in_ego_crop, world_to_ego
from lerobot_matt.evaluation.config import EvaluationInputError
from lerobot_matt.evaluation.info_gap import (
    GOAL_KINDS,
    InfoGapConfig,
    make_info_gap_env,
    map_family,
    record_goals,
    run_info_gap,
)
from lerobot_matt.evaluation.info_gap_summary import summarize_goals, write_info_gap

EGO = EgoMapParams()  # 128 cells of 2 px: offsets [-128.5, 127.5) along and across the heading


def _world(pose: tuple[float, float, float], along: float, across: float) -> np.ndarray:
    """The world point at ego offsets (along the heading, across it) from ``pose`` (image axes)."""
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    return np.array([x + along * c - across * s, y + along * s + across * c])


@pytest.mark.parametrize(
    ("along", "across", "inside"),
    [
        (0.0, 0.0, True),
        (100.0, -100.0, True),
        (-128.5, -128.5, True),  # the lower edge belongs to the first cell
        (127.5, 0.0, False),  # the upper edge is the next (missing) cell
        (127.49, 127.49, True),
        (-128.51, 0.0, False),
        (0.0, 127.5, False),
        (0.0, -128.6, False),
        (127.0, 127.0, True),  # a corner: 180 px away, still inside
        (127.0, 128.0, False),
    ],
)
def test_edges_and_corners_at_heading_zero(along: float, across: float, inside: bool) -> None:
    pose = np.array([400.0, 300.0, 0.0])
    goal = pose[:2] + np.array([along, across])
    assert bool(in_ego_crop(pose, goal, EGO)) is inside


@pytest.mark.parametrize("th", [0.3, math.pi / 2, 2.0, -math.pi / 4, math.pi - 0.01, -3.0])
def test_the_crop_turns_with_the_heading(th: float) -> None:
    pose = (500.0, 400.0, th)
    # A point given in the ego frame comes back to the same ego offsets, whatever the heading.
    for along, across in [(120.0, -60.0), (-127.0, 126.0), (40.0, 0.0)]:
        goal = _world(pose, along, across)
        np.testing.assert_allclose(world_to_ego(np.array(pose), goal), [along, across], atol=1e-9)
        assert in_ego_crop(np.array(pose), goal, EGO)
    # 170 px straight ahead is outside; the same world point is inside the crop of a pose turned by
    # 45 degrees, where it is the crop's corner.
    ahead = _world(pose, 170.0, 0.0)
    assert not in_ego_crop(np.array(pose), ahead, EGO)
    turned = np.array([pose[0], pose[1], th - math.pi / 4])
    np.testing.assert_allclose(world_to_ego(turned, ahead), [120.21, 120.21], atol=0.01)
    assert in_ego_crop(turned, ahead, EGO)


def test_crop_test_is_vectorised_over_poses_and_goals() -> None:
    poses = np.array([[100.0, 100.0, 0.0], [100.0, 100.0, math.pi / 2], [100.0, 100.0, math.pi]])
    goal = np.array([100.0, 227.0])  # 127 px along +y: ahead at pi/2, to the side otherwise
    inside = in_ego_crop(poses, np.broadcast_to(goal, (3, 2)), EGO)
    assert inside.shape == (3,) and inside.all()
    far = np.array([100.0, 229.0])  # 129 px: outside in every heading
    assert not in_ego_crop(poses, np.broadcast_to(far, (3, 2)), EGO).any()
    # heading pi: "across" is -y, so the point 128.2 px below lies at across -128.2, inside.
    assert in_ego_crop(poses[2], np.array([100.0, 228.2]), EGO)
    assert not in_ego_crop(poses[0], np.array([100.0, 228.2]), EGO)


def test_map_family_groups_the_maps() -> None:
    assert map_family("procedural-tight:900101") == "procedural-tight"
    assert map_family("procedural") == "procedural"
    assert map_family("/x/train_map_3.png") == "train_map"
    assert map_family("/x/evaluation_map.png") == "evaluation_map"


def _spy_navigator(expert: Any) -> list[np.ndarray]:
    """Wrap ``expert.nav.step`` so that each call's goal is appended to the returned list."""
    calls: list[np.ndarray] = []
    step = expert.nav.step

    def spy(pos: np.ndarray, velocity: np.ndarray, goal: np.ndarray) -> Any:
        calls.append(np.array(goal, dtype=np.float64))
        return step(pos, velocity, goal)

    expert.nav.step = spy
    return calls


@pytest.mark.parametrize("name", ["frontier", "time", "uncertainty"])
def test_the_recorded_goal_is_the_one_the_expert_navigates_to(
    name: str, make_tiny_map: Callable[[int], Path]
) -> None:
    env = make_info_gap_env(str(make_tiny_map(2)), "reference", 400)
    expert = make_expert(name)
    env.reset(seed=5)
    base: Any = env.unwrapped
    expert.reset(base.occupancy, base.params, np.random.default_rng(5))
    calls = _spy_navigator(expert)
    seen: set[str] = set()
    for _ in range(400):
        if base.world_state.frozen:
            break
        n_calls = len(calls)
        action = expert.act(ExpertView.from_world_state(base.world_state))
        kind, goal = expert.goal_kind, expert.goal_xy
        assert goal is not None and kind in GOAL_KINDS
        seen.add(kind)
        if len(calls) > n_calls:
            # Planned: the goal handed to the navigator is the recorded one.
            assert kind in ("frontier", "revisit", "none", "viewpoint", "mean")
            np.testing.assert_array_equal(calls[-1], goal)
            if expert.mode == TRACK:
                assert kind in ("viewpoint", "mean")
        else:
            # Turning onto a reached frontier (exploring) or holding a target in view: no plan.
            assert kind == ("hold" if expert.mode == TRACK else "look")
            if kind == "hold":
                distance = float(np.hypot(*(goal - base.world_state.pose[:2])))
                assert distance <= expert.params.track.hold_radius_px
        goal[:] = -1.0  # a copy: the expert's state is read-only to callers
        assert not np.array_equal(expert.goal_xy, goal)
        env.step(action)
    assert "frontier" in seen
    if name == "time":
        assert "mean" in seen or "hold" in seen  # it tracked in this episode


def test_record_goals_counts_every_decision(make_tiny_map: Callable[[int], Path]) -> None:
    spec = str(make_tiny_map(2))
    env = make_info_gap_env(spec, "reference", 120)
    expert = make_expert("uncertainty")
    ep = record_goals(expert, env, spec, 5, 120)
    assert ep.n_decisions == expert.n_decisions == 120
    np.testing.assert_array_equal(ep.step, np.arange(120))  # one decision per step from the spawn
    assert int(ep.track.sum()) == expert.mode_counts[TRACK]
    # A goal nearer than the crop's half side is inside it; one beyond its half diagonal is outside.
    assert ep.inside[ep.distance_px < 127.5].all()
    assert not ep.inside[ep.distance_px >= 128.5 * math.sqrt(2.0)].any()
    assert np.all(ep.extent_px <= ep.distance_px + 1e-9)
    assert np.all(ep.distance_px <= ep.extent_px * math.sqrt(2.0) + 1e-9)
    assert 0.0 < ep.explored <= 1.0


def test_shares_are_fractions_and_reproducible(make_tiny_map: Callable[[int], Path], tmp_path: Path) -> None:
    spec = str(make_tiny_map(4))
    cfg = InfoGapConfig(maps=(spec,), seeds=(1, 2), max_steps=60, progress=False, out_dir=tmp_path)
    first, again = run_info_gap(cfg), run_info_gap(cfg)
    assert [(e.expert, e.seed) for e in first] == [(x, s) for s in (1, 2) for x in cfg.experts]
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.inside, b.inside)
        np.testing.assert_array_equal(a.distance_px, b.distance_px)
    rows = summarize_goals(first)
    assert rows and all(0.0 <= r.outside <= 1.0 for r in rows)
    assert all(r.family == "tiny" and r.n_episodes <= 2 for r in rows)
    assert not any(r.expert == "frontier" and r.decision == "track" for r in rows)
    frontier_all = next(r for r in rows if r.expert == "frontier" and r.decision == "all")
    assert frontier_all.n_decisions == sum(e.n_decisions for e in first if e.expert == "frontier")
    outside = sum(int((~e.inside).sum()) for e in first if e.expert == "frontier")
    assert frontier_all.outside == pytest.approx(outside / frontier_all.n_decisions)
    kinds = frontier_all.goal_kinds
    assert sum(kinds.values()) == frontier_all.n_decisions and set(kinds) <= {"frontier", "revisit", "look"}
    assert sum(frontier_all.goal_kinds_outside.values()) == outside
    assert list(frontier_all.outside_by_window) == ["0-249"]  # 60 steps: one window
    assert frontier_all.outside_by_window["0-249"] == pytest.approx(frontier_all.outside)
    files = write_info_gap(tmp_path, cfg, first, rows)
    assert files["json"].is_file() and "| frontier | tiny | explore |" in files["markdown"].read_text()


def test_bad_config_names_the_field(tmp_path: Path) -> None:
    with pytest.raises(EvaluationInputError, match=r"InfoGapConfig\.experts"):
        InfoGapConfig(maps=("procedural:1",), seeds=(1,), experts=("oracle",))
    with pytest.raises(EvaluationInputError, match="does not exist"):
        InfoGapConfig(maps=(str(tmp_path / "missing.png"),), seeds=(1,))
    with pytest.raises(EvaluationInputError, match=r"InfoGapConfig\.seeds"):
        InfoGapConfig(maps=("procedural:1",), seeds=(1, 1))
    with pytest.raises(EvaluationInputError, match=r"InfoGapConfig\.max_steps"):
        InfoGapConfig(maps=("procedural:1",), seeds=(1,), max_steps=0)
