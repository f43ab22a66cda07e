"""Run an expert in the tracking env for one episode and collect its ``EpisodeStats``.

``run_expert_episode`` takes any env with the ``lerobot_matt/Tracking-v0`` API (``reset(seed=...)``, ``step``,
``info["collided"]``, ``env.unwrapped.world_state`` / ``occupancy`` / ``params``). ``WorldEnv`` is a
minimal stand-in over the pure world functions (no ego map), used for quick checks and as the
benchmark's ``--backend world``.
"""

from __future__ import annotations

import time
from typing import Any

import cv2
import numpy as np

from .base import Expert
from .episode_stats import EpisodeRecorder, EpisodeStats, redetections, visible_after_first
from .expert_view import ExpertView


class WorldEnv:
    """Gym-like wrapper of ``reset_world`` / ``step_world`` exposing what ``run_expert_episode`` needs."""

    def __init__(self, occupancy: Any, params: Any) -> None:
        self.occupancy = occupancy
        self.params = params
        self.world_state: Any = None

    @property
    def unwrapped(self) -> WorldEnv:
        return self

    def reset(self, seed: int) -> tuple[None, dict[str, Any]]:
        from lerobot_matt.envs.world import reset_world

        self.world_state = reset_world(self.occupancy, self.params, seed)
        return None, {}

    def step(self, action: np.ndarray) -> tuple[None, float, bool, bool, dict[str, Any]]:
        from lerobot_matt.envs.world import step_world

        # Same action convention as TrackingEnv: a fraction of max_step, the world works in px.
        displacement = np.clip(action, -1.0, 1.0) * self.params.agent.max_step
        res = step_world(self.world_state, displacement, self.occupancy, self.params)
        return None, 0.0, bool(res.terminated), False, {"collided": bool(self.world_state.collided)}


def reachable_region(free: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """The 8-connected free component containing ``xy`` (the space an explorer can reach)."""
    _, labels = cv2.connectedComponents(np.asarray(free, dtype=np.uint8), connectivity=8)
    x, y = int(np.rint(xy[0])), int(np.rint(xy[1]))
    lab = labels[y, x]
    return labels == lab if lab else np.asarray(free, dtype=bool)


def run_expert_episode(expert: Expert, env: Any, seed: int, steps: int, map_name: str = "") -> EpisodeStats:
    """One episode of ``steps`` steps; the expert's Generator is seeded with ``seed`` as well."""
    t_start, c_start = time.perf_counter(), time.thread_time()
    env.reset(seed=seed)
    u = env.unwrapped
    expert.reset(u.occupancy, u.params, np.random.default_rng(seed))
    ws = u.world_state
    rec = EpisodeRecorder(reachable_region(u.occupancy.free, ws.pose[:2]))
    env_s = env_cpu_s = 0.0
    for _ in range(steps):
        action = expert.act(ExpertView.from_world_state(u.world_state))
        t0, c0 = time.perf_counter(), time.thread_time()
        _, _, terminated, truncated, info = env.step(action)
        env_s += time.perf_counter() - t0
        env_cpu_s += time.thread_time() - c0
        rec.record(u.world_state, expert.mode, bool(info["collided"]))
        if terminated or truncated:
            break
    ws = u.world_state
    det = np.asarray(rec.detected_now)
    n = int(ws.n_targets)
    n_steps = len(rec.modes)
    return EpisodeStats(
        expert=expert.name,
        map_name=map_name,
        seed=seed,
        steps=n_steps,
        n_targets=n,
        coverage=rec.coverage(ws.known),
        coverage_curve=rec.curve,
        collisions=rec.collisions,
        ever_detected=int(np.asarray(ws.ever_detected)[:n].sum()),
        visible_80=visible_after_first(det[:, :n], 80),
        redetections_20=redetections(det[:, :n], 20),
        mean_sum_logdet=float(np.mean(rec.sum_logdet)) if rec.sum_logdet else 0.0,
        track_fraction=float(np.mean([m == "track" for m in rec.modes])) if rec.modes else 0.0,
        decision_ms=1e3 * expert.decision_s / max(expert.n_decisions, 1),
        decision_cpu_ms=1e3 * expert.decision_cpu_s / max(expert.n_decisions, 1),
        env_ms=1e3 * env_s / max(n_steps, 1),
        env_cpu_ms=1e3 * env_cpu_s / max(n_steps, 1),
        episode_s=time.perf_counter() - t_start,
        episode_cpu_s=time.thread_time() - c_start,
        rrt_ms=list(expert.rrt_query_ms),
        rrt_cpu_ms=list(expert.rrt_query_cpu_ms),
        search_cpu_ms=list(expert.search_cpu_ms),
        fallbacks=expert.nav.n_fallbacks if expert.nav is not None else 0,
        fallback_counts=expert.fallback_counts,
        decisions=expert.n_decisions,
    )
