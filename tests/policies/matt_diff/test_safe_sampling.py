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
from lerobot_matt.policies.matt_diff.encoders.egocentric import world_to_agent_points
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS
from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy
from lerobot_matt.policies.matt_diff.safe_sampling import (
    EXPLORE_WINDOW_PX,
    SafetyCounters,
    SafetyDynamics,
    select_chunk,
    unexplored_share,
)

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


def test_motion_tie_break_keeps_the_direction_and_is_no_intervention() -> None:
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
        tie_break="motion",
    )
    torch.testing.assert_close(chunk[0], candidates[0, 3])  # the draw along the velocity
    torch.testing.assert_close(chunk[1], candidates[1, 0])  # no velocity: the first draw
    assert counters.interventions == 0  # a tie-break far from walls is not a safety intervention
    draw = select_chunk(candidates, torch.zeros(2, 3), velocity, ego, dyn, 10.0, tie_break="draw")
    torch.testing.assert_close(draw, candidates[:, 0])
    with pytest.raises(
        ValueError, match=r"tie_break must be one of \('motion', 'draw', 'explore'\), got 'best'"
    ):
        select_chunk(candidates, torch.zeros(2, 3), velocity, ego, dyn, comfort_px=10.0, tie_break="best")


def test_tie_break_field_is_checked(make_config: Callable[..., MattDiffConfig]) -> None:
    assert make_config().safe_tie_break == "motion"
    with pytest.raises(ValueError, match=r"MattDiffConfig\.safe_tie_break must be one of .*got 'best'"):
        make_config(safe_tie_break="best")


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


def test_unexplored_share_matches_a_direct_count() -> None:
    dyn = SafetyDynamics(max_step_px=10.0, momentum=0.5, footprint_px=5.0)
    gen = torch.Generator().manual_seed(3)
    ego = torch.zeros(2, 4, 128, 128)
    ego[:, 0] = (torch.rand(2, 128, 128, generator=gen) < 0.5).float()
    ego[:, 1] = (torch.rand(2, 128, 128, generator=gen) < 0.5).float() * (1 - ego[:, 0])
    pose = torch.tensor([[50.0, 60.0, 0.7], [200.0, 10.0, -2.0]])
    ends = pose[:, None, :2] + torch.randn(2, 5, 2, generator=gen) * 40.0  # (B=2, N=5, 2)
    share = unexplored_share(ends, pose, ego, dyn)
    local = world_to_agent_points(ends, pose)
    half = EXPLORE_WINDOW_PX / dyn.px_per_cell
    for i in range(2):
        for k in range(5):
            col, row = ((local[i, k] + 128.0) / 2.0).tolist()
            c0, c1 = (max(0, min(128, round(x))) for x in (col - half, col + half))
            r0, r1 = (max(0, min(128, round(x))) for x in (row - half, row + half))
            window = ego[i, :, r0:r1, c0:c1]
            free = ((window[0] > 0) | (window[1] > 0)).sum()
            expected = float((window[1] > 0).sum() / max(int(free), 1))
            assert share[i, k].item() == pytest.approx(expected, abs=1e-6)


def test_explore_tie_break_heads_for_unexplored_space_and_is_no_intervention() -> None:
    dyn = SafetyDynamics(max_step_px=10.0, momentum=0.5, footprint_px=5.0)
    ego = torch.zeros(1, 4, 128, 128)
    ego[0, 0] = 1.0  # all free and explored ...
    ego[0, 0, :, 64 + 20 :] = 0.0
    ego[0, 1, :, 64 + 20 :] = 1.0  # ... except ahead of the agent (+column = along the heading), beyond 40 px
    directions = torch.tensor([[0.0, 1.0], [-1.0, 0.0], [1.0, 0.0], [0.0, -1.0]])
    candidates = directions[None, :, None, :].expand(1, -1, 8, -1) * 0.8  # (B=1, N=4, T_a=8, 2)
    counters = SafetyCounters()
    kwargs = dict(pose=torch.zeros(1, 3), ego_map=ego, dyn=dyn, comfort_px=10.0, counters=counters)
    moving_down = torch.tensor([[0.0, 3.0]])
    chunk = select_chunk(candidates, velocity=moving_down, tie_break="explore", **kwargs)
    torch.testing.assert_close(chunk[0], candidates[0, 2])  # towards the unexplored half, against the motion
    assert counters.interventions == 0
    # The motion rule on the same state keeps the velocity's direction: the rules differ here.
    chunk = select_chunk(candidates, velocity=moving_down, tie_break="motion", **kwargs)
    torch.testing.assert_close(chunk[0], candidates[0, 0])


def test_robust_momentum_rejects_a_chunk_that_only_momentum_keeps_short_of_a_wall() -> None:
    # A wall across the heading at u = 26.5 px (cell column 77). The chunk: 4 steps of 0.6 forward from
    # rest. With momentum 0.5 the agent lags (3, 4.5, 5.25, 5.6 px per step: 18.4 px, 8.1 px short of
    # the wall); without momentum it moves 6 px per step (24 px, 2.5 px short), inside the 5.04 px the
    # footprint needs. An env without momentum (the paper protocol) would run it into the wall.
    dyn = SafetyDynamics(max_step_px=10.0, momentum=0.5, footprint_px=5.0)
    ego = torch.ones(1, 4, 128, 128)
    ego[0, :2, :, 77] = 0.0
    candidates = torch.tensor([[[[0.6, 0.0]] * 4]])  # (B=1, N=1, T_a=4, 2)
    pose, velocity = torch.tensor([[100.0, 100.0, 0.0]]), torch.zeros(1, 2)
    for robust, fallbacks in ((False, 0), (True, 1)):
        counters = SafetyCounters()
        chunk = select_chunk(
            candidates, pose, velocity, ego, dataclasses.replace(dyn, robust_momentum=robust), 10.0, counters
        )
        assert counters.fallbacks == fallbacks, robust
        assert torch.equal(chunk[0], candidates[0, 0]) is not robust


def test_robust_momentum_field_reaches_the_dynamics(make_config: Callable[..., MattDiffConfig]) -> None:
    assert not make_config(safe_sampling=True).safety_dynamics().robust_momentum
    assert make_config(safe_sampling=True, safe_robust_momentum=True).safety_dynamics().robust_momentum
