"""``episodes.pkl``: every ``EpisodeResult`` of a run, so that runs on several machines can be merged.

``episodes.csv`` / ``results.json`` hold per-episode scalars only; the paper's Table pools per-target
averages and the figures need per-step curves and snapshots, so a merge needs the whole results. They
are pickled (numpy arrays and dataclasses of this package): load only archives your own runs wrote.
"""

from __future__ import annotations

import pickle
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lerobot_matt.evaluation.episode_metrics import EpisodeResult

ARCHIVE = "episodes.pkl"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class RunArchive:
    """One run: its ``results.json`` meta, the method labels in report order, and every episode."""

    meta: dict[str, Any]
    methods: tuple[str, ...]
    results: list[EpisodeResult]


def save_archive(
    out_dir: Path, methods: Sequence[str], results: Sequence[EpisodeResult], meta: Mapping[str, Any]
) -> Path:
    path = Path(out_dir) / ARCHIVE
    payload = {
        "format_version": FORMAT_VERSION,
        "meta": dict(meta),
        "methods": list(methods),
        "results": list(results),
    }
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        pickle.dump(payload, fh, protocol=pickle.HIGHEST_PROTOCOL)
    tmp.replace(path)
    return path


def load_archive(run_dir: Path) -> RunArchive:
    path = Path(run_dir) / ARCHIVE
    if not path.is_file():
        raise FileNotFoundError(
            f"{run_dir}: no {ARCHIVE}; it is written by `lerobot-matt evaluate` (rerun the evaluation there)"
        )
    with open(path, "rb") as fh:
        payload = pickle.load(fh)
    if payload.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: format version {payload.get('format_version')}, expected {FORMAT_VERSION}")
    return RunArchive(dict(payload["meta"]), tuple(payload["methods"]), list(payload["results"]))
