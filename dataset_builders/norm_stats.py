"""``meta/stats.json`` as the policies expect it (docs/dataset.md), after a build and after an edit.

LeRobot computes array statistics over the last axis only, so a slot of the (K,) target mask that was
never detected has min == max == 0, which MIN_MAX turns into a constant -1 (notes section 2.3); the
same would happen to an ego-map channel that is constant. The ego-map statistics are per channel in
decoded units (``dataset_episode.ego_map_stats``). The policy excludes both keys from normalisation
(docs/dataset.md); so that a processor that does apply MIN_MAX still maps them sensibly,
:func:`fix_stats` sets their min/max to the declared value range [0, 1]. Other keys are untouched.

LeRobot's dataset tools rewrite ``meta/stats.json``: ``delete_episodes``, ``split`` and ``merge`` aggregate
the per-episode statistics (the ego map keeps its (4, 1, 1) per-channel shape, but the mask's min/max go
back to the raw per-slot values, e.g. 0/0 for a slot never detected), and ``recompute_stats`` recomputes
every array feature with LeRobot's own rule, which gives the ego map 128 "per-column" statistics in raw
code units 0..255. :func:`restore_stats` recomputes the exact per-channel ego-map statistics from the
data files (one 256-bin histogram per channel, streamed one batch at a time) and then applies
:func:`fix_stats`; every other key keeps LeRobot's values.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from lerobot_matt.dataset_builders.dataset_episode import ego_code_histogram, ego_map_stats_from_histogram
from lerobot_matt.dataset_builders.features import (
    EGO_CHANNELS,
    EGO_LEVELS,
    EGO_SIZE,
    OBS_EGO_MAP,
    OBS_TARGET_MASK,
)
from lerobot_matt.dataset_builders.provenance import write_json_atomic

STATS = Path("meta") / "stats.json"
_BATCH_ROWS = 256  # 16 MiB of codes per batch


def _unit_range(stats: dict[str, Any]) -> dict[str, Any]:
    out = dict(stats)
    out["min"] = np.zeros_like(np.asarray(stats["min"], dtype=np.float64)).tolist()
    out["max"] = np.ones_like(np.asarray(stats["max"], dtype=np.float64)).tolist()
    return out


def fix_stats(root: Path) -> dict[str, Any]:
    """Rewrite ``root/meta/stats.json`` in place (idempotent) and return the new statistics."""
    path = root / STATS
    with open(path) as fh:
        stats: dict[str, Any] = json.load(fh)
    for key in (OBS_EGO_MAP, OBS_TARGET_MASK):
        if key in stats:
            stats[key] = _unit_range(stats[key])
    write_json_atomic(path, stats)
    return stats


def data_files(root: Path) -> list[Path]:
    files = sorted((root / "data").glob("*/*.parquet"))
    if not files:
        raise FileNotFoundError(f"no data files under {root / 'data'}")
    return files


def dataset_ego_map_stats(root: Path) -> dict[str, np.ndarray]:
    """Exact per-channel statistics of every frame's ego map (``ego_map_stats`` of the whole dataset)."""
    hist = np.zeros((EGO_CHANNELS, EGO_LEVELS + 1), dtype=np.int64)
    n_frames = 0
    for path in data_files(root):
        for batch in pq.ParquetFile(path).iter_batches(batch_size=_BATCH_ROWS, columns=[OBS_EGO_MAP]):
            column = batch.column(0)
            flat = column.storage if hasattr(column, "storage") else column
            for _ in range(3):  # three nesting levels: channel, row, column
                flat = flat.flatten()
            codes = flat.to_numpy(zero_copy_only=False)
            if codes.dtype != np.uint8 or codes.size != len(column) * EGO_CHANNELS * EGO_SIZE * EGO_SIZE:
                raise ValueError(
                    f"{path}: {OBS_EGO_MAP} is not uint8 ({EGO_CHANNELS}, {EGO_SIZE}, {EGO_SIZE}) codes"
                )
            hist += ego_code_histogram(codes.reshape(len(column), EGO_CHANNELS, EGO_SIZE, EGO_SIZE))
            n_frames += len(column)
    return ego_map_stats_from_histogram(hist, n_frames)


def restore_stats(root: Path) -> dict[str, Any]:
    """Rewrite ``root/meta/stats.json``: exact ego-map statistics, then the [0, 1] ranges of fix_stats."""
    path = root / STATS
    stats: dict[str, Any] = json.loads(path.read_text())
    if OBS_EGO_MAP not in stats:
        raise KeyError(f"{path} has no {OBS_EGO_MAP!r} statistics")
    stats[OBS_EGO_MAP] = {k: v.tolist() for k, v in dataset_ego_map_stats(root).items()}
    write_json_atomic(path, stats)
    return fix_stats(root)
