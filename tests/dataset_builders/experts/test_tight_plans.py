"""The experts on tight plans: 12 px passages, HouseExpo doors at their real scale, lattice mazes.

The acceptance figures (20 tight plans, 1000 steps) come from ``lerobot-matt perf experts`` (see
docs/floor_plans.md); these are short runs of the same code that fail if a passage stops the agent.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lerobot_matt.dataset_builders.experts import ExpertView, make_expert
from lerobot_matt.dataset_builders.experts.expert_episode import WorldEnv, run_expert_episode
from lerobot_matt.envs.world import (
    AgentParams,
    OccupancyMap,
    WorldParams,
    load_houseexpo_json,
    load_map,
    reset_world,
)

from .conftest import FIXED_MARGIN

PRESETS = {
    "paper": AgentParams(collision_mode="block"),
    "reference": AgentParams(momentum=0.5, heading_smoothing=0.3, collision_mode="block"),
}


def _two_rooms(passage_px: int, length_px: int = 60) -> OccupancyMap:
    """Rooms of 120 x 120 px joined by a straight corridor ``passage_px`` wide."""
    w = 2 * 120 + length_px + 20
    free = np.zeros((140, w), dtype=bool)
    free[10:130, 10:130] = True
    free[10:130, 130 + length_px : 250 + length_px] = True
    y0 = 70 - passage_px // 2
    free[y0 : y0 + passage_px, 130 : 130 + length_px] = True
    return OccupancyMap(free=free, name=f"two-rooms-{passage_px}px")


def _explore(occ: OccupancyMap, agent: AgentParams, start: tuple[float, float], steps: int, params=None):
    env = WorldEnv(occ, WorldParams(agent=agent))
    expert = make_expert("frontier", params)
    env.reset(seed=0)
    env.world_state = ws = reset_world(occ, env.params, 0, robot_xy=start, robot_th=0.0)
    expert.reset(occ, env.params, np.random.default_rng(0))
    collisions = 0
    for _ in range(steps):
        _, _, _, _, info = env.step(expert.act(ExpertView.from_world_state(ws)))
        collisions += info["collided"]
    known = ws.known_padded[ws.pad : -ws.pad, ws.pad : -ws.pad]
    return known, collisions, expert


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_a_12px_corridor_is_traversed_without_collisions(preset: str) -> None:
    occ = _two_rooms(12)
    known, collisions, _ = _explore(occ, PRESETS[preset], (40.0, 70.0), 400)
    far_room = occ.free[:, 200:]
    assert collisions == 0
    assert (known[:, 200:] & far_room).sum() > 0.8 * far_room.sum()


def test_fixed_margin_experts_stop_at_a_12px_corridor() -> None:
    # The reason for the adaptive margin: footprint + a fixed 8 px margin needs 25 px of width.
    occ = _two_rooms(12)
    known, collisions, _ = _explore(occ, PRESETS["paper"], (40.0, 70.0), 300, FIXED_MARGIN)
    assert collisions == 0 and (known[:, 200:] & occ.free[:, 200:]).sum() < 0.3 * occ.free[:, 200:].sum()


def _houseexpo(tmp_path: Path) -> Path:
    """Two 4 x 4 m rooms, a 0.15 m wall and a 0.8 m door between them (HouseExpo coordinates)."""
    verts = [
        [0, 0], [4, 0], [4, 1.6], [4.15, 1.6], [4.15, 0], [8.15, 0], [8.15, 4],
        [4.15, 4], [4.15, 2.4], [4, 2.4], [4, 4], [0, 4],
    ]  # fmt: skip
    path = tmp_path / "two_rooms.json"
    path.write_text(json.dumps({"verts": verts, "bbox": {"min": [0, 0], "max": [8.15, 4]}}))
    return path


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_houseexpo_doors_of_0_8m_at_20px_per_m(tmp_path: Path, preset: str) -> None:
    occ = load_houseexpo_json(_houseexpo(tmp_path), pixels_per_meter=20.0)
    door = occ.free[:, 25 + 80 : 25 + 83]  # the door's wall columns (0.15 m = 3 px)
    assert 12 <= door.any(axis=1).sum() <= 16  # the 0.8 m door: 16 px less the outline
    known, collisions, _ = _explore(occ, PRESETS[preset], (50.0, 60.0), 500)
    second = occ.free.copy()
    second[:, : 25 + 83] = False
    assert collisions == 0
    assert (known & second).sum() > 0.8 * second.sum()


@pytest.mark.parametrize("spec", ["procedural-maze:3", "procedural-tight:4"])
def test_tight_procedural_plans_short_run(spec: str) -> None:
    occ = load_map(spec)
    env = WorldEnv(occ, WorldParams(agent=PRESETS["reference"]))
    stats = [run_expert_episode(make_expert(name), env, 57, 300, spec) for name in ("frontier", "time")]
    assert all(s.collisions == 0 for s in stats)
    assert stats[0].coverage > 0.3


def test_same_seed_same_episode_on_a_maze() -> None:
    occ = load_map("procedural-maze:1")
    env = WorldEnv(occ, WorldParams(agent=PRESETS["reference"]))
    runs = []
    for _ in range(2):
        expert = make_expert("uncertainty")
        env.reset(seed=3)
        expert.reset(occ, env.params, np.random.default_rng(3))
        actions = []
        for _ in range(150):
            a = expert.act(ExpertView.from_world_state(env.world_state))
            env.step(a)
            actions.append(a)
        runs.append(np.stack(actions))
    np.testing.assert_array_equal(runs[0], runs[1])
