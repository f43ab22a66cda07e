"""``DatasetEpisode``: one finished episode as stacked feature arrays, made in a worker process.

The worker also computes the per-episode statistics of the user features, so the single writer
process does not spend its time on them (``compat/fast_write.py``): LeRobot's own ``compute_episode_stats``
for every key except the ego map. For the ego map LeRobot would pool 65,536 values per frame over the
last axis into 128 meaningless "per-column" statistics at 3-4 ms per frame; we store exact per-channel
statistics instead, shape (4, 1, 1) like LeRobot's image statistics and in the decoded [0, 1] units,
from one 256-bin histogram per channel (0.1 ms per frame). This deliberately differs from LeRobot.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from lerobot.datasets.compute_stats import DEFAULT_QUANTILES, compute_episode_stats
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.dataset_builders.features import (
    EGO_LEVELS,
    NEXT_DONE,
    NEXT_REWARD,
    OBS_EGO_MAP,
    OBS_TARGET_MASK,
    OBS_TARGETS,
    decode_ego_map_np,
)
from lerobot_matt.dataset_builders.plan import EpisodeSpec

# The per-step columns an episode source collects; ``stack_frames`` turns them into the feature arrays.
COLUMNS = ("state", "targets", "mask", "ego", "action", "r")


@dataclass
class DatasetEpisode:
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


def stack_frames(columns: Mapping[str, Sequence[np.ndarray]]) -> dict[str, np.ndarray]:
    """The feature arrays of an episode from its per-step ``COLUMNS`` (``ego`` already uint8 codes).

    Every frame is an observation and the action taken there; the last frame ends the episode
    (``next.done``), whether it terminated, was truncated or ran to ``max_steps``.
    """
    done = np.zeros((len(columns["action"]), 1), dtype=bool)
    done[-1] = True
    return {
        OBS_STATE: np.stack(columns["state"]).astype(np.float32),
        OBS_TARGETS: np.stack(columns["targets"]).astype(np.float32),
        OBS_TARGET_MASK: np.stack(columns["mask"]).astype(np.float32),
        OBS_EGO_MAP: np.stack(columns["ego"]),
        ACTION: np.stack(columns["action"]),
        NEXT_REWARD: np.stack(columns["r"]),
        NEXT_DONE: done,
    }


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


def with_stats(record: DatasetEpisode, features: dict[str, dict[str, Any]]) -> DatasetEpisode:
    """Fill ``record.stats`` exactly as ``DatasetWriter.save_episode`` would compute them."""
    check_frames(record.frames, features)
    data = {}
    for key, ft in features.items():
        values = record.frames[key]
        # save_episode reshapes (1,) features to (T,) before computing their stats.
        data[key] = values.reshape(values.shape[0]) if tuple(ft["shape"]) == (1,) else values
    ego = data.pop(OBS_EGO_MAP, None)
    stats = compute_episode_stats(data, {k: v for k, v in features.items() if k in data})
    if ego is not None:
        stats[OBS_EGO_MAP] = ego_map_stats(ego)
    # LeRobot's key order (the feature order) fixes the column order of meta/episodes.
    record.stats = {key: stats[key] for key in features if key in stats}
    return record


def ego_map_stats(codes: np.ndarray) -> dict[str, np.ndarray]:
    """Exact per-channel statistics of uint8 ego-map codes (T, C, H, W), in decoded units (codes / 255)."""
    return ego_map_stats_from_histogram(ego_code_histogram(codes), codes.shape[0])


def ego_code_histogram(codes: np.ndarray) -> np.ndarray:
    """(C, 256) counts of each code per channel of ego maps (T, C, H, W); histograms of parts add up."""
    return np.stack(
        [np.bincount(codes[:, c].reshape(-1), minlength=EGO_LEVELS + 1) for c in range(codes.shape[1])]
    )


def ego_map_stats_from_histogram(hist: np.ndarray, n_frames: int) -> dict[str, np.ndarray]:
    """The statistics of :func:`ego_map_stats` from a (C, 256) code histogram over ``n_frames`` frames."""
    n_channels = hist.shape[0]
    levels = decode_ego_map_np(np.arange(EGO_LEVELS + 1)).astype(
        np.float64
    )  # the float32 values the policy sees
    total = hist.sum(axis=1, keepdims=True).astype(np.float64)
    mean = (hist * levels).sum(axis=1) / total[:, 0]
    var = (hist * (levels[None, :] - mean[:, None]) ** 2).sum(axis=1) / total[:, 0]
    cdf = np.cumsum(hist, axis=1) / total
    present = hist > 0
    out = {
        "min": levels[present.argmax(axis=1)],
        "max": levels[EGO_LEVELS - present[:, ::-1].argmax(axis=1)],
        "mean": mean,
        "std": np.sqrt(var),
    }
    quantiles = {f"q{int(q * 100):02d}": levels[(cdf >= q).argmax(axis=1)] for q in DEFAULT_QUANTILES}
    shaped = {key: value.reshape(n_channels, 1, 1) for key, value in out.items()}
    shaped["count"] = np.array([n_frames])  # LeRobot's key order: min, max, mean, std, count, q..
    shaped.update({key: value.reshape(n_channels, 1, 1) for key, value in quantiles.items()})
    return shaped
