"""``EpisodeRecord``: one finished episode as stacked feature arrays, made in a worker process.

The worker also computes LeRobot's per-episode statistics of the user features (the same
``compute_episode_stats`` call ``save_episode`` would make), so the single writer process does not
spend its time on the ego map's quantile histograms (see ``fast_write.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from lerobot.datasets.compute_stats import compute_episode_stats

from lerobot_matt.dataset_builders.plan import EpisodeSpec


@dataclass
class EpisodeRecord:
    """Attributes:
    spec: the planned episode.
    frames: feature name -> (T, *shape) array with the feature's dtype.
    provenance: what made the episode (expert, map, seeds, env parameters, end reason).
    stats: LeRobot episode statistics of the user features (filled by :func:`with_stats`).
    """

    spec: EpisodeSpec
    frames: dict[str, np.ndarray]
    provenance: dict[str, Any]
    stats: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)

    @property
    def length(self) -> int:
        return int(next(iter(self.frames.values())).shape[0])

    def frame(self, t: int) -> dict[str, Any]:
        """The ``add_frame`` dict of step ``t`` (task included)."""
        out: dict[str, Any] = {key: values[t] for key, values in self.frames.items()}
        out["task"] = self.spec.task
        return out


def check_frames(frames: dict[str, np.ndarray], features: dict[str, dict[str, Any]]) -> int:
    """Validate keys, dtypes and shapes against the feature spec; returns the episode length."""
    if set(frames) != set(features):
        raise ValueError(f"episode features {sorted(frames)} differ from the dataset's {sorted(features)}")
    lengths = {key: values.shape[0] for key, values in frames.items()}
    if len(set(lengths.values())) != 1 or 0 in lengths.values():
        raise ValueError(f"episode arrays have inconsistent or zero lengths: {lengths}")
    for key, ft in features.items():
        values = frames[key]
        if values.dtype != np.dtype(ft["dtype"]) or values.shape[1:] != tuple(ft["shape"]):
            raise ValueError(
                f"{key}: expected {ft['dtype']} (T, {tuple(ft['shape'])}), got {values.dtype} {values.shape}"
            )
    return next(iter(lengths.values()))


def with_stats(record: EpisodeRecord, features: dict[str, dict[str, Any]]) -> EpisodeRecord:
    """Fill ``record.stats`` exactly as ``DatasetWriter.save_episode`` would compute them."""
    check_frames(record.frames, features)
    data = {}
    for key, ft in features.items():
        values = record.frames[key]
        # save_episode reshapes (1,) features to (T,) before computing their stats.
        data[key] = values.reshape(values.shape[0]) if tuple(ft["shape"]) == (1,) else values
    record.stats = compute_episode_stats(data, features)
    return record
