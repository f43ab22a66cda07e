"""Per-episode statistics of an expert run (what the acceptance criteria and the benchmark report)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

CURVE_EVERY = 100


def redetections(detected_now: np.ndarray, min_gap: int) -> int:
    """Number of re-detections: steps where a target is detected again after >= ``min_gap`` unseen steps.

    ``detected_now``: (T, K) bool. First detections do not count.
    """
    total = 0
    for col in np.asarray(detected_now, dtype=bool).T:
        idx = np.flatnonzero(col)
        if idx.size > 1:
            total += int((np.diff(idx) - 1 >= min_gap).sum())
    return total


def visible_after_first(detected_now: np.ndarray, window: int) -> list[float]:
    """Per target: fraction of the ``window`` steps after its first detection in which it is detected."""
    out = []
    det = np.asarray(detected_now, dtype=bool)
    for col in det.T:
        idx = np.flatnonzero(col)
        if idx.size and idx[0] + 1 < det.shape[0]:
            out.append(float(col[idx[0] + 1 : idx[0] + 1 + window].mean()))
    return out


@dataclass
class EpisodeStats:
    """Figures of one episode. ``coverage_curve[i]`` = explored fraction after (i + 1) * 100 steps."""

    expert: str
    map_name: str
    seed: int
    steps: int
    n_targets: int
    coverage: float
    coverage_curve: list[float]
    collisions: int
    ever_detected: int
    visible_80: list[float]
    redetections_20: int
    mean_sum_logdet: float
    track_fraction: float
    decision_ms: float
    decision_cpu_ms: float
    env_ms: float
    env_cpu_ms: float
    episode_s: float
    episode_cpu_s: float
    rrt_ms: list[float] = field(default_factory=list)
    rrt_cpu_ms: list[float] = field(default_factory=list)
    search_cpu_ms: list[float] = field(default_factory=list)
    fallbacks: int = 0
    fallback_counts: dict[str, int] = field(default_factory=dict)
    decisions: int = 0


class EpisodeRecorder:
    """Accumulates per-step quantities (agent-side and, for scoring only, the env's detection flags)."""

    def __init__(self, reachable: np.ndarray) -> None:
        self.reachable = np.asarray(reachable, dtype=bool)
        self.n_reachable = max(int(self.reachable.sum()), 1)
        self.detected_now: list[np.ndarray] = []
        self.sum_logdet: list[float] = []
        self.modes: list[str] = []
        self.curve: list[float] = []
        self.collisions = 0

    def coverage(self, known: np.ndarray) -> float:
        return float((np.asarray(known, dtype=bool) & self.reachable).sum()) / self.n_reachable

    def record(self, ws: Any, mode: str, collided: bool) -> None:
        det_now = np.asarray(ws.detected_now, dtype=bool)
        detected = np.asarray(ws.detected, dtype=bool)
        self.detected_now.append(det_now.copy())
        if detected.any():
            _, ld = np.linalg.slogdet(np.asarray(ws.cov)[detected])
            self.sum_logdet.append(float(ld.sum()))
        else:
            self.sum_logdet.append(0.0)
        self.modes.append(mode)
        self.collisions += int(bool(collided))
        if len(self.modes) % CURVE_EVERY == 0:
            self.curve.append(self.coverage(ws.known))
