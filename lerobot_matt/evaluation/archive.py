"""``episodes.npz``: every ``EpisodeResult`` of a run, so that runs on several machines can be merged.

``episodes.csv`` / ``results.json`` hold per-episode scalars only; the paper's Table pools per-target
averages and the figures need per-step curves and snapshots, so a merge needs the whole results.

The archive is an ``np.savez_compressed`` file read with ``allow_pickle=False``: numeric / bool arrays
plus one UTF-8 JSON header (format name and version, the run's meta, the method labels, each episode's
scalars and dicts of floats). Nothing in it is code, so an archive from another machine is safe to
merge. Python floats survive JSON exactly (shortest repr; NaN / inf as ``NaN`` / ``Infinity``) and the
arrays keep their dtype and bytes, so a loaded ``EpisodeResult`` equals the saved one field for field.
The pickled ``episodes.pkl`` of earlier versions is refused, never unpickled.
"""

from __future__ import annotations

import dataclasses
import json
import zipfile
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_matt.envs.world.metrics import TargetAverages
from lerobot_matt.evaluation.episode_metrics import EpisodeResult
from lerobot_matt.evaluation.evaluation_record import Snapshot

ARCHIVE = "episodes.npz"
# Written by earlier versions (pickle): recognised only to refuse it.
LEGACY_ARCHIVE = "episodes.pkl"
FORMAT = "lerobot-matt-episodes"
# 1 was the pickled episodes.pkl; 2 is this npz + JSON header.
FORMAT_VERSION = 2
_HEADER = "header"

_EPISODE_ARRAYS = ("nll_paper", "nll_reference", "n_detected", "pose")
_TARGET_ARRAYS = tuple(f.name for f in dataclasses.fields(TargetAverages))
_SNAPSHOT_ARRAYS = tuple(f.name for f in dataclasses.fields(Snapshot) if f.name != "step")
_FLOAT_DICTS = ("paper", "reference_episode", "behaviour")
# Header scalar fields of one episode and the JSON types they must have.
_EPISODE_SCALARS: dict[str, type | tuple[type, ...]] = {
    "method": str,
    "seed": int,
    "episode": int,
    "n_targets": int,
    # JSON writes a float as a float; an int here (a hand-edited file) is the same number.
    "wall_s": (int, float),
}


@dataclass(frozen=True)
class RunArchive:
    """One run: its ``results.json`` meta, the method labels in report order, and every episode."""

    meta: dict[str, Any]
    methods: tuple[str, ...]
    results: list[EpisodeResult]


def _episode_header(result: EpisodeResult) -> dict[str, Any]:
    entry: dict[str, Any] = {
        "method": str(result.method),
        "seed": int(result.seed),
        "episode": int(result.episode),
        "n_targets": int(result.n_targets),
        "wall_s": float(result.wall_s),
    }
    for name in _FLOAT_DICTS:
        entry[name] = {str(k): float(v) for k, v in getattr(result, name).items()}
    entry["snapshot_steps"] = [int(s.step) for s in result.snapshots]
    return entry


def _episode_arrays(index: int, result: EpisodeResult) -> dict[str, np.ndarray]:
    arrays = {f"e{index}.{name}": getattr(result, name) for name in _EPISODE_ARRAYS}
    arrays |= {f"e{index}.targets.{name}": getattr(result.reference_targets, name) for name in _TARGET_ARRAYS}
    for j, snap in enumerate(result.snapshots):
        arrays |= {f"e{index}.s{j}.{name}": getattr(snap, name) for name in _SNAPSHOT_ARRAYS}
    return {key: np.asarray(value) for key, value in arrays.items()}


def save_archive(
    out_dir: Path, methods: Sequence[str], results: Sequence[EpisodeResult], meta: Mapping[str, Any]
) -> Path:
    path = Path(out_dir) / ARCHIVE
    header = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "meta": dict(meta),
        "methods": list(methods),
        "episodes": [_episode_header(r) for r in results],
    }
    arrays: dict[str, np.ndarray] = {
        _HEADER: np.frombuffer(json.dumps(header, allow_nan=True).encode("utf-8"), dtype=np.uint8)
    }
    for i, result in enumerate(results):
        arrays |= _episode_arrays(i, result)
    for key, value in arrays.items():
        if value.dtype.hasobject:
            raise TypeError(
                f"{path}: archive array {key!r} has dtype {value.dtype}; only plain arrays are stored"
            )
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)  # type: ignore[arg-type]
    tmp.replace(path)
    return path


class _Reader:
    """The arrays of one archive, read eagerly; every problem is a ValueError naming the file."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            loaded = np.load(path, allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                raise ValueError(f"holds a single {type(loaded).__name__}, not an npz archive")
            with loaded as data:
                self.arrays = {key: data[key] for key in data.files}
        except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError) as exc:
            raise ValueError(
                f"{path} is not a readable {ARCHIVE} archive ({type(exc).__name__}: {exc}); "
                "it may be truncated: copy it again or re-run the evaluation"
            ) from exc
        self.used: set[str] = set()

    def array(self, key: str) -> np.ndarray:
        if key not in self.arrays:
            raise ValueError(f"{self.path}: archive lacks the array {key!r}")
        self.used.add(key)
        return self.arrays[key]

    def header(self) -> dict[str, Any]:
        raw = self.array(_HEADER)
        if raw.dtype != np.uint8 or raw.ndim != 1:
            raise ValueError(f"{self.path}: archive header has dtype {raw.dtype} / shape {raw.shape}")
        try:
            header = json.loads(raw.tobytes().decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{self.path}: archive header is not JSON: {exc}") from exc
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            got = header.get("format") if isinstance(header, dict) else type(header).__name__
            raise ValueError(f"{self.path}: not a {FORMAT} archive (format {got!r})")
        if header.get("format_version") != FORMAT_VERSION:
            raise ValueError(
                f"{self.path}: format version {header.get('format_version')!r}, this code reads "
                f"{FORMAT_VERSION}: re-run the evaluation with this version"
            )
        return header


def _field(path: Path, where: str, entry: Mapping[str, Any], name: str, kind: type | tuple[type, ...]) -> Any:
    if name not in entry:
        raise ValueError(f"{path}: {where} lacks the field {name!r}")
    value = entry[name]
    # bool is an int to isinstance; no field of the archive is a bool.
    if isinstance(value, bool) or not isinstance(value, kind):
        raise ValueError(f"{path}: {where} field {name!r} is {value!r}, expected {kind}")
    return value


def _float_dict(path: Path, where: str, entry: Mapping[str, Any], name: str) -> dict[str, float]:
    raw = _field(path, where, entry, name, dict)
    out = {}
    for key, value in raw.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{path}: {where} {name}[{key!r}] is {value!r}, expected a number")
        out[key] = float(value)
    return out


def _read_episode(reader: _Reader, index: int, entry: Any) -> EpisodeResult:
    path, where = reader.path, f"episode {index}"
    if not isinstance(entry, dict):
        raise ValueError(f"{path}: {where} is {type(entry).__name__}, expected an object")
    scalars = {name: _field(path, where, entry, name, kind) for name, kind in _EPISODE_SCALARS.items()}
    scalars["wall_s"] = float(scalars["wall_s"])
    steps = _field(path, where, entry, "snapshot_steps", list)
    snapshots = []
    for j, step in enumerate(steps):
        if isinstance(step, bool) or not isinstance(step, int):
            raise ValueError(f"{path}: {where} snapshot_steps[{j}] is {step!r}, expected an int")
        arrays = {name: reader.array(f"e{index}.s{j}.{name}") for name in _SNAPSHOT_ARRAYS}
        snapshots.append(Snapshot(step=step, **arrays))
    targets = TargetAverages(**{n: reader.array(f"e{index}.targets.{n}") for n in _TARGET_ARRAYS})
    floats = {name: _float_dict(path, where, entry, name) for name in _FLOAT_DICTS}
    arrays = {name: reader.array(f"e{index}.{name}") for name in _EPISODE_ARRAYS}
    return EpisodeResult(
        method=scalars["method"],
        seed=scalars["seed"],
        episode=scalars["episode"],
        n_targets=scalars["n_targets"],
        paper=floats["paper"],
        reference_episode=floats["reference_episode"],
        reference_targets=targets,
        behaviour=floats["behaviour"],
        nll_paper=arrays["nll_paper"],
        nll_reference=arrays["nll_reference"],
        n_detected=arrays["n_detected"],
        pose=arrays["pose"],
        wall_s=scalars["wall_s"],
        snapshots=snapshots,
    )


def load_archive(run_dir: Path) -> RunArchive:
    """Read ``run_dir/episodes.npz`` without running any code from it.

    ``FileNotFoundError`` when there is none; ``ValueError`` naming the file for a pickled archive of an
    earlier version, a file that is not an archive or is truncated, another format version, a missing
    field or array, or arrays the header does not account for.
    """
    path = Path(run_dir) / ARCHIVE
    if not path.is_file():
        legacy = Path(run_dir) / LEGACY_ARCHIVE
        if legacy.is_file():
            raise ValueError(
                f"{legacy} is a pickled archive of an earlier version; pickle files are not loaded "
                f"(unpickling can run arbitrary code): re-run the evaluation there to write {ARCHIVE}"
            )
        raise FileNotFoundError(
            f"{run_dir}: no {ARCHIVE}; it is written by `lerobot-matt evaluate` (rerun the evaluation there)"
        )
    reader = _Reader(path)
    header = reader.header()
    meta = _field(path, "header", header, "meta", dict)
    methods = _field(path, "header", header, "methods", list)
    if not all(isinstance(m, str) for m in methods):
        raise ValueError(f"{path}: header methods {methods!r} must be strings")
    episodes = _field(path, "header", header, "episodes", list)
    results = [_read_episode(reader, i, entry) for i, entry in enumerate(episodes)]
    extra = sorted(set(reader.arrays) - reader.used)
    if extra:
        raise ValueError(f"{path}: arrays {extra[:5]} (of {len(extra)}) belong to no episode of the header")
    return RunArchive(dict(meta), tuple(methods), results)
