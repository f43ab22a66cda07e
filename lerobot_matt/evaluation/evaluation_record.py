"""What one evaluation episode records: per-timestep arrays and a few full-map snapshots for the figures."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Snapshot:
    """The world at one timestep, for the trajectory figure (paper Figure 3).

    ``known`` / ``fov_mask`` are (H, W) bool; beliefs are the raw Kalman beliefs, (K, ...).
    """

    step: int
    pose: np.ndarray
    known: np.ndarray
    fov_mask: np.ndarray
    target_pos: np.ndarray
    exists: np.ndarray
    mu: np.ndarray
    cov: np.ndarray
    detected: np.ndarray


@dataclass
class EvaluationRecord:
    """Per-timestep arrays of one episode; index 0 is the spawn state after ``reset``, T = steps + 1.

    Attributes:
        target_pos: (T, K, 2) true positions, NaN rows for slots without a target.
        exists: (T, K) bool. mu / cov: (T, K, 2) / (T, K, 2, 2) raw Kalman beliefs.
        detected: (T, K) the detected set I^(D). detected_now: (T, K) the slots updated this step (I+).
        pose: (T, 3). collided / frozen: (T,) bool. explored: (T,) explored free fraction.
        reward: (T,) env reward (0 at the spawn state).
        terminated / truncated: how the episode ended (terminated = collision under ``terminate``).
    """

    method: str
    seed: int
    episode: int
    target_pos: np.ndarray
    exists: np.ndarray
    mu: np.ndarray
    cov: np.ndarray
    detected: np.ndarray
    detected_now: np.ndarray
    pose: np.ndarray
    collided: np.ndarray
    frozen: np.ndarray
    explored: np.ndarray
    reward: np.ndarray
    terminated: bool
    truncated: bool
    wall_s: float
    snapshots: list[Snapshot] = field(default_factory=list)

    @property
    def n_steps(self) -> int:
        """Env steps taken (the spawn state is not a step)."""
        return int(self.pose.shape[0]) - 1


class EvaluationRecordBuilder:
    """Accumulates one timestep at a time; ``build`` stacks the lists into an ``EvaluationRecord``."""

    _KEYS = (
        "target_pos",
        "exists",
        "mu",
        "cov",
        "detected",
        "detected_now",
        "pose",
        "collided",
        "frozen",
        "explored",
        "reward",
    )

    def __init__(self) -> None:
        self._rows: dict[str, list[np.ndarray]] = {key: [] for key in self._KEYS}
        self.snapshots: list[Snapshot] = []

    def append(self, **values: np.ndarray | float | bool) -> None:
        missing = set(self._KEYS) - set(values)
        if missing:
            raise ValueError(f"EvaluationRecordBuilder.append lacks {sorted(missing)}")
        for key in self._KEYS:
            self._rows[key].append(np.array(values[key], copy=True))

    def build(
        self, method: str, seed: int, episode: int, terminated: bool, truncated: bool, wall_s: float
    ) -> EvaluationRecord:
        stacked = {key: np.stack(rows) for key, rows in self._rows.items()}
        return EvaluationRecord(
            method=method,
            seed=seed,
            episode=episode,
            terminated=terminated,
            truncated=truncated,
            wall_s=wall_s,
            snapshots=list(self.snapshots),
            **stacked,
        )
