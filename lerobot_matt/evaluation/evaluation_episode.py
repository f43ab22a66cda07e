"""Run one method for one episode on the tracking env and record what the metrics need."""

from __future__ import annotations

import time
from collections.abc import Collection
from typing import Any

import gymnasium as gym
import numpy as np

from lerobot_matt.envs.world import kalman
from lerobot_matt.evaluation.evaluation_record import EvaluationRecord, EvaluationRecordBuilder, Snapshot
from lerobot_matt.evaluation.method_protocol import Method


def _row(base: Any, info: dict[str, Any], reward: float) -> dict[str, Any]:
    ws = base.world_state
    exists = np.asarray(info["target_exists"], dtype=bool)
    return {
        "target_pos": np.asarray(info["target_pos"], dtype=np.float64),
        "exists": exists,
        "mu": ws.mu,
        "cov": ws.cov,
        "detected": ws.detected & exists,
        "detected_now": ws.detected_now & exists,
        "pose": ws.pose,
        "collided": bool(ws.collided),
        "frozen": bool(ws.frozen),
        "explored": float(info["explored_fraction"]),
        "reward": float(reward),
    }


def _snapshot(base: Any, row: dict[str, Any], step: int) -> Snapshot:
    ws = base.world_state
    return Snapshot(
        step=step,
        pose=np.array(ws.pose, copy=True),
        known=np.array(ws.known, dtype=bool, copy=True),
        fov_mask=np.array(ws.fov_mask, dtype=bool, copy=True),
        target_pos=row["target_pos"].copy(),
        exists=row["exists"].copy(),
        mu=np.array(ws.mu, copy=True),
        cov=np.array(ws.cov, copy=True),
        detected=row["detected"].copy(),
    )


def apply_prior_only(record: EvaluationRecord, base: Any) -> EvaluationRecord:
    """Replace the beliefs by the Kalman prior predicted t times and drop every detection.

    This is the ``never_detect`` reference row (the released evaluation's own baseline row): what the
    metrics say about an agent that never sees anything, computed with the env's own prior and
    hypothesised process noise.
    """
    params = base.params.kalman
    occupancy = base.occupancy
    k = record.mu.shape[1]
    mu0, cov0 = kalman.prior(params, k, occupancy.width, occupancy.height)
    steps = np.arange(record.mu.shape[0], dtype=np.float64)
    cov = np.broadcast_to(cov0, record.cov.shape).copy()
    cov[..., 0, 0] += steps[:, None] * params.process_noise[0]
    cov[..., 1, 1] += steps[:, None] * params.process_noise[1]
    record.mu = np.broadcast_to(mu0, record.mu.shape).copy()
    record.cov = cov
    record.detected = np.zeros_like(record.detected)
    record.detected_now = np.zeros_like(record.detected_now)
    record.snapshots = [
        Snapshot(
            step=s.step,
            pose=s.pose,
            known=s.known,
            fov_mask=np.zeros_like(s.fov_mask),
            target_pos=s.target_pos,
            exists=s.exists,
            mu=mu0.copy(),
            cov=cov[s.step].copy(),
            detected=np.zeros_like(s.detected),
        )
        for s in record.snapshots
    ]
    return record


def method_seed(seed: int, sampling_seed: int) -> int:
    """The seed a method is reset with: the episode seed itself for ``sampling_seed`` 0 (the documented
    runs), else a 32-bit hash of both. 32 bits, because torch's CPU generator keeps only the low 32 bits
    of a seed: ``seed + (k << 32)`` would redraw nothing."""
    if sampling_seed == 0:
        return seed
    return int(np.random.SeedSequence([seed, sampling_seed]).generate_state(1, dtype=np.uint32)[0])


def run_evaluation_episode(
    env: gym.Env,
    method: Method,
    *,
    method_name: str,
    seed: int,
    episode: int,
    max_steps: int,
    snapshot_steps: Collection[int] = (),
    prior_only: bool = False,
    sampling_seed: int = 0,
) -> EvaluationRecord:
    """One episode: ``env.reset(seed=seed)``, then ``max_steps`` steps or until the env ends it.

    The spawn state is recorded as timestep 0 (the reference records it too), so a full episode has
    ``max_steps + 1`` rows. ``snapshot_steps`` are the timesteps copied in full for the figures; the last
    recorded timestep is snapshotted as well when it is earlier than the largest requested one.
    The method is reset with ``method_seed(seed, sampling_seed)``.
    """
    start = time.perf_counter()
    obs, info = env.reset(seed=seed)
    method.reset(method_seed(seed, sampling_seed))
    base: Any = env.unwrapped  # a TrackingEnv (world_state, occupancy, params)
    builder = EvaluationRecordBuilder()
    wanted = set(int(s) for s in snapshot_steps)
    row = _row(base, info, 0.0)
    builder.append(**row)
    if 0 in wanted:
        builder.snapshots.append(_snapshot(base, row, 0))
    terminated = truncated = False
    for t in range(1, max_steps + 1):
        # A frozen agent (reference protocol) ignores every later action: stop querying the method.
        action = np.zeros(2, np.float32) if base.world_state.frozen else method.act(obs, env)
        obs, reward, terminated, truncated, info = env.step(action)
        row = _row(base, info, float(reward))
        builder.append(**row)
        if t in wanted:
            builder.snapshots.append(_snapshot(base, row, t))
        if terminated or truncated:
            break
    # An episode that ended early (a collision under the paper protocol) still shows where it ended.
    last_shot = builder.snapshots[-1].step if builder.snapshots else -1
    if wanted and last_shot < t < max(wanted):
        builder.snapshots.append(_snapshot(base, row, t))
    record = builder.build(
        method_name, seed, episode, bool(terminated), bool(truncated), time.perf_counter() - start
    )
    return apply_prior_only(record, base) if prior_only else record
