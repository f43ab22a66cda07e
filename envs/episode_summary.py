"""What one tracking episode amounts to: its success and the paper's per-episode metrics.

**Success.** An episode is a success when every target that exists was detected at least once (it was
inside the field of view and its Kalman filter was updated), and the episode did not end in a
collision: neither terminated by one (``collision_mode="terminate"``, the paper preset) nor frozen at a
wall (``"freeze"``, the reference preset). Tracking has no goal state to reach; finding every target is
what tracking them requires first, and collisions are the failure the paper reports for the learned
policy. How *well* the targets were tracked is not a yes/no question: the NLL, entropy and RMSE below
measure it.

**Metrics.** The paper's per-step formulas (its RMSE / NLL / entropy equations, section "Episode-Averaged
Results": over the detected set I^(D), undetected targets as N(0, Sigma_bar);
``envs.world.metrics.step_metrics``, which the env computes every step), averaged over the episode by
``envs.world.metrics.paper_episode_means``, the spawn state included, exactly as ``lerobot-matt
evaluate`` reports them in its "paper's formulas" table. They are *not* the paper's Table: the Table's
numbers come from the per-target terms of the authors' evaluation, time-averaged per target over every
step (detected or not) and pooled over all targets, which only ``lerobot-matt evaluate`` computes
(``table_rmse_px`` there: a tracked episode's per-step RMSE is a few px where its Table RMSE is
hundreds). Hence the names ``*_per_step``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from lerobot_matt.envs.world.metrics import EpisodeSeries, StepMetrics, paper_episode_means
from lerobot_matt.envs.world.state import WorldState

# The name of each ``StepMetrics`` formula in every output: ``info["metrics"]`` of one step, the episode
# means of ``info["episode_metrics"]`` (the lerobot-eval JSONL) and ``lerobot-matt evaluate``'s files.
PER_STEP_NAMES: dict[str, str] = {
    "rmse": "rmse_per_step_px",
    "nll": "nll_per_step",
    "entropy": "entropy_per_step",
}

# Key -> meaning, in the order written to ``info["episode_metrics"]`` (and the docs).
EPISODE_METRICS: dict[str, str] = {
    "is_success": "every existing target detected at least once and no collision ending",
    PER_STEP_NAMES["nll"]: "mean over the episode of the per-step NLL (the paper's per-step formula)",
    PER_STEP_NAMES["entropy"]: (
        "mean over the episode of the per-step entropy (the paper's per-step formula: sum of log det)"
    ),
    PER_STEP_NAMES["rmse"]: (
        "mean over the steps with a detected target of the per-step RMSE [px] (the paper's per-step "
        "formula: mean ||y - mu|| over I^(D)); None if nothing was detected"
    ),
    "explored_fraction": "fraction of the free space explored at the end",
    "targets_detected": "targets detected at least once",
    "n_targets": "targets in the episode",
    "collision_terminated": "the episode was terminated by a collision (paper preset)",
    "collision_freeze": "the agent ended frozen at a wall (reference preset)",
    "steps": "env steps taken",
}


def is_success(targets_detected: int, n_targets: int, collision_terminated: bool, frozen: bool) -> bool:
    """The success rule of the module docstring."""
    return targets_detected == n_targets and not collision_terminated and not frozen


class EpisodeLog:
    """The per-step paper metrics of the current episode (index 0: the spawn state after ``reset``)."""

    __slots__ = ("_entropy", "_n_detected", "_nll", "_rmse")

    def __init__(self) -> None:
        self._rmse: list[float] = []
        self._nll: list[float] = []
        self._entropy: list[float] = []
        self._n_detected: list[int] = []

    def clear(self) -> None:
        for values in (self._rmse, self._nll, self._entropy, self._n_detected):
            values.clear()

    def append(self, m: StepMetrics) -> None:
        self._rmse.append(m.rmse)
        self._nll.append(m.nll)
        self._entropy.append(m.entropy)
        self._n_detected.append(m.n_detected)

    def summary(self, state: WorldState, explored_fraction: float, terminated: bool) -> dict[str, Any]:
        """The ``EPISODE_METRICS`` of the episode so far; JSON-ready (an undefined RMSE is None)."""
        if not self._nll:
            raise RuntimeError("EpisodeLog.summary needs at least the spawn state (call reset first)")
        means = paper_episode_means(
            EpisodeSeries(
                rmse=np.asarray(self._rmse),
                nll=np.asarray(self._nll),
                entropy=np.asarray(self._entropy),
                n_detected=np.asarray(self._n_detected),
            )
        )
        exists = state.target_exists
        n_targets = int(exists.sum())
        detected = int((state.ever_detected & exists).sum())
        collision_terminated = bool(terminated and state.collided)
        frozen = bool(state.frozen)
        return {
            "is_success": is_success(detected, n_targets, collision_terminated, frozen),
            PER_STEP_NAMES["nll"]: means["nll"],
            PER_STEP_NAMES["entropy"]: means["entropy"],
            PER_STEP_NAMES["rmse"]: means["rmse"] if math.isfinite(means["rmse"]) else None,
            "explored_fraction": float(explored_fraction),
            "targets_detected": detected,
            "n_targets": n_targets,
            "collision_terminated": collision_terminated,
            "collision_freeze": frozen,
            "steps": int(state.step),
        }
