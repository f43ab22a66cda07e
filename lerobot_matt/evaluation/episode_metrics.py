"""From an ``EvaluationRecord`` to the numbers we report: the paper's metrics in both aggregations, plus
the behaviour metrics that actually separate methods (detection, exploration, collisions, motion)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lerobot_matt.envs.world import metrics as M
from lerobot_matt.evaluation.evaluation_record import EvaluationRecord, Snapshot

# Scalar per-episode metrics, in report order: key -> (short column header, description).
BEHAVIOUR_METRICS: dict[str, tuple[str, str]] = {
    "detected_fraction": ("detected", "fraction of existing target-timesteps with a Kalman update (I+)"),
    "tracked_fraction": ("in I^(D)", "fraction of existing target-timesteps in the detected set I^(D)"),
    "targets_ever_detected": ("ever detected", "targets detected at least once per episode"),
    "targets_ever_detected_fraction": (
        "ever detected frac.",
        "fraction of the episode's targets ever detected",
    ),
    "first_detection_step": ("first det. [steps]", "step of the first detection (episodes with one)"),
    "explored_fraction": ("explored", "fraction of the free space explored at the end"),
    "collisions": ("collisions", "steps whose move hit a wall"),
    "collision_freeze": ("frozen", "episode ended frozen at a wall (reference protocol), 0/1"),
    "freeze_step": ("freeze step", "step of the collision freeze (frozen episodes only)"),
    "collision_terminated": ("coll. end", "episode terminated by a collision (paper protocol), 0/1"),
    "path_length": ("path [px]", "path length"),
    "episode_steps": ("steps", "env steps taken"),
    "interventions": (
        "interventions",
        "safety interventions: chunks replaced by safe sampling (matt_diff_safe), steps replaced by the "
        "privileged shield (*_shield); NaN for other methods",
    ),
}


@dataclass
class EpisodeResult:
    """Everything the report needs from one episode (small; the raw record stays in the worker)."""

    method: str
    seed: int
    episode: int
    n_targets: int
    paper: dict[str, float]
    reference_episode: dict[str, float]
    reference_targets: M.TargetAverages
    behaviour: dict[str, float]
    nll_paper: np.ndarray
    nll_reference: np.ndarray
    n_detected: np.ndarray
    pose: np.ndarray
    wall_s: float
    snapshots: list[Snapshot] = field(default_factory=list)


def _first_true(flags: np.ndarray) -> float:
    idx = np.flatnonzero(flags)
    return float(idx[0]) if idx.size else math.nan


def behaviour_metrics(record: EvaluationRecord) -> dict[str, float]:
    """Detection / exploration / collision / motion scalars of one episode (NaN where undefined)."""
    exists = record.exists
    n_target_time = int(exists.sum())
    now = record.detected_now & exists
    ever = now.any(axis=0) & exists.any(axis=0)
    n_targets = int(exists.any(axis=0).sum())
    steps = np.diff(record.pose[:, :2], axis=0)
    frozen_end = bool(record.frozen[-1])
    return {
        "detected_fraction": now.sum() / n_target_time if n_target_time else math.nan,
        "tracked_fraction": (record.detected & exists).sum() / n_target_time if n_target_time else math.nan,
        "targets_ever_detected": float(ever.sum()),
        "targets_ever_detected_fraction": ever.sum() / n_targets if n_targets else math.nan,
        "first_detection_step": _first_true(now.any(axis=1)),
        "explored_fraction": float(record.explored[-1]),
        "collisions": float(record.collided[1:].sum()),
        "collision_freeze": float(frozen_end),
        "freeze_step": _first_true(record.frozen) if frozen_end else math.nan,
        "collision_terminated": float(record.terminated and bool(record.collided[-1])),
        "path_length": float(np.hypot(steps[:, 0], steps[:, 1]).sum()),
        "episode_steps": float(record.n_steps),
        "interventions": math.nan,  # filled by the runner from the method's own count
    }


def evaluate_record(
    record: EvaluationRecord, sigma_bar_px: float, cov_cap_px: float = 250.0
) -> EpisodeResult:
    """Compute every reported number of one episode.

    ``sigma_bar_px`` is the paper's undetected covariance Sigma_bar = sigma_bar_px^2 I; ``cov_cap_px`` the
    reference code's eigenvalue cap (250 px).
    """
    series = M.batch_step_metrics(
        record.target_pos, record.exists, record.mu, record.cov, record.detected, sigma_bar_px
    )
    terms = M.reference_step_terms(record.target_pos, record.exists, record.mu, record.cov, cov_cap_px)
    with np.errstate(invalid="ignore"):
        n_exist = record.exists.sum(axis=1)
        nll_ref = np.where(n_exist > 0, np.nansum(terms.nll, axis=1) / np.maximum(n_exist, 1), np.nan)
    return EpisodeResult(
        method=record.method,
        seed=record.seed,
        episode=record.episode,
        n_targets=int(record.exists.any(axis=0).sum()),
        paper=M.paper_episode_means(series),
        reference_episode=M.reference_episode_means(terms, record.exists),
        reference_targets=M.reference_target_averages(terms, record.exists),
        behaviour=behaviour_metrics(record),
        nll_paper=series.nll,
        nll_reference=nll_ref,
        n_detected=series.n_detected,
        pose=record.pose,
        wall_s=record.wall_s,
        snapshots=record.snapshots,
    )
