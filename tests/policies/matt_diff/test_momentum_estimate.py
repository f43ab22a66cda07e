"""The online momentum estimate against the env's own dynamics (``step_agent``), and its use by safe
sampling: with it, one config predicts the motion of both protocols' dynamics."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest
import torch

from lerobot_matt.envs.presets import make_params
from lerobot_matt.envs.world.agent import step_agent
from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy
from lerobot_matt.policies.matt_diff.momentum_estimate import MAX_MOMENTUM, MomentumEstimate
from lerobot_matt.policies.matt_diff.safe_sampling import (
    SafetyCounters,
    SafetyDynamics,
    select_chunk,
    swept_points,
)

from .test_safe_sampling import as_batch, corridor_env


def run_estimate(
    momentum: float, steps: int, free: np.ndarray | None = None, seed: int = 0
) -> tuple[MomentumEstimate, int]:
    """Random commands through ``step_agent`` with ``momentum``; float32 poses, as the env observes
    them. Returns the estimate and how many moves the env rejected."""
    rng = np.random.default_rng(seed)
    agent = dataclasses.replace(make_params("reference").agent, momentum=momentum, collision_mode="block")
    free = np.ones((400, 400), dtype=bool) if free is None else free
    pose, vel = np.array([200.0, 200.0, 0.0]), np.zeros(2)
    est = MomentumEstimate(prior=0.5, max_step_px=agent.max_step)
    rejected = 0
    for _ in range(steps):
        est.observe(torch.from_numpy(pose[:2].astype(np.float32))[None])
        action = torch.from_numpy(rng.uniform(-1.2, 1.2, size=2).astype(np.float32))[None]
        est.executed(action)
        step = step_agent(pose, vel, action[0].numpy().astype(np.float64) * agent.max_step, free, agent)
        rejected += step.collided
        pose, vel = step.pose, step.velocity
    est.observe(torch.from_numpy(pose[:2].astype(np.float32))[None])
    return est, rejected


@pytest.mark.parametrize("momentum", [0.0, 0.3, 0.5, 0.8])
def test_identifies_the_env_momentum(momentum: float) -> None:
    est, _ = run_estimate(momentum, steps=40)
    assert abs(float(est.momentum()[0]) - momentum) < 0.02


def test_before_any_evidence_it_is_the_prior() -> None:
    est = MomentumEstimate(prior=0.5, max_step_px=10.0)
    with pytest.raises(RuntimeError, match="observe a pose first"):
        est.momentum()
    est.observe(torch.zeros(3, 2))
    torch.testing.assert_close(est.momentum(), torch.full((3,), 0.5))


def test_one_chunk_of_evidence_outweighs_the_prior() -> None:
    est, _ = run_estimate(0.0, steps=4)
    assert float(est.momentum()[0]) < 0.15


def test_rejected_moves_add_no_evidence() -> None:
    # A 60 px box: random commands run into its walls often; the env rejects those moves but still
    # updates its momentum state, which a naive fit would read as a high momentum.
    free = np.zeros((400, 400), dtype=bool)
    free[170:230, 170:230] = True
    est, rejected = run_estimate(0.0, steps=200, free=free, seed=1)
    assert rejected > 20  # the test is not vacuous
    assert float(est.momentum()[0]) < 0.05


def test_estimate_stays_in_range() -> None:
    for moved, expected in ((30.0, 0.0), (-30.0, MAX_MOMENTUM)):
        est = MomentumEstimate(prior=0.5, max_step_px=10.0)
        est.observe(torch.zeros(1, 2))
        est.executed(torch.tensor([[1.0, 0.0]]))  # 10 px from rest
        # 30 px: farther than any momentum in [0, 1) carries (m = -2); -30 px: backwards (m = 4).
        est.observe(torch.tensor([[moved, 0.0]]))
        assert float(est.momentum()[0]) == pytest.approx(expected), moved


def test_tensor_momentum_equals_the_dynamics_field() -> None:
    # One computation: a per-sample momentum tensor gives what SafetyDynamics(momentum=m) gives.
    dyn = SafetyDynamics(max_step_px=10.0, momentum=0.5, footprint_px=5.0)
    g = torch.Generator().manual_seed(0)
    actions = torch.rand(2, 8, 4, 2, generator=g) * 2 - 1
    pose = torch.tensor([[100.0, 100.0, 0.3], [50.0, 80.0, -1.0]])
    velocity = torch.tensor([[3.0, -1.0], [0.0, 2.0]])
    m = torch.tensor([0.0, 0.7])
    points, end = swept_points(actions, pose, velocity, dyn, m)
    for i, mi in enumerate(m.tolist()):
        ref_points, ref_end = swept_points(
            actions[i : i + 1], pose[i : i + 1], velocity[i : i + 1], dataclasses.replace(dyn, momentum=mi)
        )
        torch.testing.assert_close(points[i : i + 1], ref_points)
        torch.testing.assert_close(end[i : i + 1], ref_end)


def test_identified_momentum_rejects_what_only_the_prior_keeps_short_of_a_wall() -> None:
    # 4 steps of 0.6 from rest towards a wall 26.5 px ahead clear it with momentum 0.5 (the agent lags
    # its commands) and not without. The estimate of an env without momentum says so.
    dyn = SafetyDynamics(max_step_px=10.0, momentum=0.5, footprint_px=5.0)
    ego = torch.ones(1, 4, 128, 128)
    ego[0, :2, :, 77] = 0.0
    candidates = torch.tensor([[[[0.6, 0.0]] * 4]])
    pose, velocity = torch.tensor([[100.0, 100.0, 0.0]]), torch.zeros(1, 2)
    for momentum, fallbacks in ((0.5, 0), (0.0, 1)):
        counters = SafetyCounters()
        select_chunk(candidates, pose, velocity, ego, dyn, 10.0, counters, momentum=torch.tensor([momentum]))
        assert counters.fallbacks == fallbacks, momentum


@pytest.mark.closed_loop
@pytest.mark.parametrize(("preset_momentum", "expected"), [(0.0, 0.0), (0.5, 0.5)])
def test_policy_identifies_the_env_it_runs_in(
    make_config: Callable[..., MattDiffConfig], preset_momentum: float, expected: float
) -> None:
    env = corridor_env()
    env.params = dataclasses.replace(
        env.params, agent=dataclasses.replace(env.params.agent, momentum=preset_momentum)
    )
    torch.manual_seed(0)
    policy = MattDiffPolicy(make_config(safe_sampling=True, safe_identify_momentum=True)).eval()
    obs, _ = env.reset(
        seed=0, options={"robot_xy": [60.0, 110.0], "robot_th": 0.0, "targets_xy": [[195.0, 110.0]]}
    )
    policy.reset()
    for _ in range(24):
        obs, _, _, _, info = env.step(policy.select_action(as_batch(obs)).numpy()[0])
        assert not info["collided"]
    policy.select_action(as_batch(obs))  # observes the last step
    assert policy._momentum is not None
    assert abs(float(policy._momentum.momentum()[0]) - expected) < 0.05
    policy.reset()  # a new episode starts from the prior
    policy.select_action(as_batch(obs))
    torch.testing.assert_close(policy._momentum.momentum(), torch.tensor([0.5]))


def test_on_by_default_and_needs_safe_sampling(make_config: Callable[..., MattDiffConfig]) -> None:
    assert MattDiffPolicy(make_config(safe_sampling=True))._momentum is not None
    assert MattDiffPolicy(make_config(safe_sampling=True, safe_identify_momentum=False))._momentum is None
    assert MattDiffPolicy(make_config(safe_sampling=False, safe_identify_momentum=True))._momentum is None
