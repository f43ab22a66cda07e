"""Safe sampling in a corridor where most sampled chunks hit a wall: the executed chunk must not.

The oracle is the env itself: the ego map comes from ``TrackingEnv`` (its own geometry), and each chunk
is executed with the env's dynamics and collision check (swept, block mode)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import torch
from lerobot.utils.constants import OBS_STATE

from lerobot_matt.envs.presets import make_params
from lerobot_matt.envs.tracking_env import TrackingEnv
from lerobot_matt.envs.world import OccupancyMap
from lerobot_matt.envs.world.agent import step_agent
from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS
from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy
from lerobot_matt.policies.matt_diff.safe_sampling import SafetyCounters, SafetyDynamics, select_chunk

from ..conftest import SAFE_DYNAMICS

CORRIDOR_HALF_WIDTH = 7  # a 14 px corridor: 4.5 px of lateral play for the 5 px footprint


def corridor_env() -> TrackingEnv:
    free = np.zeros((220, 220), dtype=bool)
    free[110 - CORRIDOR_HALF_WIDTH : 110 + CORRIDOR_HALF_WIDTH, 10:210] = True
    params = make_params("reference")
    params = dataclasses.replace(
        params,
        agent=dataclasses.replace(
            params.agent, collision_mode="block", swept_collision=True, spawn_clearance=4.0
        ),
    )
    return TrackingEnv(map=OccupancyMap(free=free, name="corridor"), params=params, num_targets=1)


def as_batch(obs: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    return {
        OBS_STATE: torch.from_numpy(obs["agent_pos"])[None],
        OBS_TARGETS: torch.from_numpy(obs["targets"])[None],
        OBS_TARGET_MASK: torch.from_numpy(obs["target_mask"])[None],
        OBS_EGO_MAP: torch.from_numpy(obs["ego_map"])[None],
    }


def collides(env: TrackingEnv, chunk: np.ndarray) -> bool:
    """Would executing ``chunk`` (T_a, 2) normalised from the env's current state hit a wall?"""
    ws, agent, free = env.world_state, env.params.agent, env.occupancy.free
    pose, vel = ws.pose, ws.velocity
    for a in chunk:
        step = step_agent(pose, vel, np.asarray(a, dtype=np.float64) * agent.max_step, free, agent)
        if step.collided:
            return True
        pose, vel = step.pose, step.velocity
    return False


@pytest.fixture
def safe_policy(make_config: Callable[..., MattDiffConfig]) -> MattDiffPolicy:
    cfg = make_config(safe_sampling=True, safe_n_candidates=8)
    torch.manual_seed(0)
    return MattDiffPolicy(cfg).eval()


@pytest.mark.closed_loop
def test_executed_chunks_never_hit_the_corridor_walls(safe_policy: MattDiffPolicy) -> None:
    env = corridor_env()
    plain_hits = plain_total = 0
    for episode in range(3):
        obs, _ = env.reset(
            seed=episode,
            options={"robot_xy": [110.0, 110.0], "robot_th": 0.3 * episode, "targets_xy": [[195.0, 110.0]]},
        )
        safe_policy.reset()
        torch.manual_seed(episode)
        for _ in range(6):  # 6 chunks of T_a steps
            batch = as_batch(obs)
            # How often would the policy's own draws hit the wall from here? (the same draws safe
            # sampling chooses among: the first of every N is what plain sampling executes)
            with torch.no_grad():
                chunk = safe_policy.predict_action_chunk(batch).numpy()[0]
            plain_hits += collides(env, chunk)
            plain_total += 1
            for _ in range(safe_policy.config.n_action_steps):
                action = safe_policy.select_action(as_batch(obs)).numpy()[0]
                obs, _, _, _, info = env.step(action)
                assert not info["collided"], "safe sampling executed a colliding action"
    # The untrained policy's draws mostly hit a wall: the test is not vacuous.
    assert plain_hits / plain_total > 0.5
    assert safe_policy.safety_counters.interventions > 0


def test_fallback_when_no_candidate_clears() -> None:
    dyn = SafetyDynamics(max_step_px=10.0, momentum=0.5, footprint_px=5.0)
    ego = torch.zeros(1, 4, 128, 128)
    ego[0, 0, 60:68, 60:68] = 1.0  # an 16 px box of free space around the agent, walls beyond
    candidates = torch.ones(1, 8, 4, 2)  # every draw runs diagonally into the wall
    pose = torch.tensor([[100.0, 100.0, 0.0]])
    chunk = select_chunk(candidates, pose, torch.tensor([[5.0, 0.0]]), ego, dyn, comfort_px=10.0)
    # Brake first: with momentum 0.5 the command -v / max_step cancels the velocity.
    torch.testing.assert_close(chunk[0, 0], torch.tensor([-0.5, 0.0]))
    assert chunk[0, 1:].norm(dim=-1).max() <= 0.151


def test_far_from_walls_the_first_draw_is_kept() -> None:
    dyn = SafetyDynamics(max_step_px=10.0, momentum=0.5, footprint_px=5.0)
    ego = torch.ones(1, 4, 128, 128)  # all free
    candidates = torch.randn(2, 8, 4, 2, generator=torch.Generator().manual_seed(1)).clamp(-1, 1)
    ego = ego.expand(2, -1, -1, -1)
    pose = torch.zeros(2, 3)
    chunk = select_chunk(candidates, pose, torch.zeros(2, 2), ego, dyn, comfort_px=10.0)
    torch.testing.assert_close(chunk, candidates[:, 0])


def test_ties_keep_the_direction_of_motion_and_are_no_intervention() -> None:
    dyn = SafetyDynamics(max_step_px=10.0, momentum=0.5, footprint_px=5.0)
    ego = torch.ones(2, 4, 128, 128)  # all free: every draw ties at the comfort cap
    directions = torch.tensor([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    candidates = directions[None, :, None, :].expand(2, -1, 4, -1) * 0.8  # (B=2, N=4, T_a=4, 2)
    velocity = torch.tensor([[0.0, -3.0], [0.0, 0.0]])  # moving up; standing still
    counters = SafetyCounters()
    chunk = select_chunk(
        candidates,
        torch.zeros(2, 3),
        velocity,
        ego,
        dyn,
        comfort_px=10.0,
        counters=counters,
    )
    torch.testing.assert_close(chunk[0], candidates[0, 3])  # the draw along the velocity
    torch.testing.assert_close(chunk[1], candidates[1, 0])  # no velocity: the first draw
    assert counters.interventions == 0  # a tie-break far from walls is not a safety intervention


def test_needs_dynamics_or_says_which(make_config: Callable[..., MattDiffConfig]) -> None:
    cfg = make_config(safe_sampling=True, safe_momentum=None)
    with pytest.raises(ValueError, match=r"needs \['safe_momentum'\]"):
        MattDiffPolicy(cfg)


def test_dynamics_from_dataset_provenance(make_config: Callable[..., MattDiffConfig], tmp_path: Any) -> None:
    import json

    (tmp_path / "meta").mkdir()
    env_params = dataclasses.asdict(make_params("reference"))
    (tmp_path / "meta" / "matt_build.json").write_text(json.dumps({"env_params": env_params}))
    meta = type("Meta", (), {"root": tmp_path})()
    unset = dict.fromkeys(SAFE_DYNAMICS)
    policy = MattDiffPolicy(make_config(safe_sampling=True, **unset), dataset_meta=meta)
    dyn = policy.config.safety_dynamics()
    assert (dyn.momentum, dyn.max_step_px, dyn.footprint_px, dyn.px_per_cell) == (0.5, 10.0, 5.0, 2.0)
    assert math.isclose(dyn.required_clearance_px, 5 / math.sqrt(2) + 1 + 0.5)
