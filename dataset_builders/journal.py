"""Per-episode journal: every finished episode is on disk before the writer sees it.

A worker saves each episode it finishes as ``.matt_build/journal/episode_NNNNNN.npz.z`` (an ``.npz``
compressed with zlib level 1, written to a temporary name and renamed, so a file is either complete
or absent; about 0.2 ms and 4 KB per frame, against 0.4-1.5 ms for ``np.savez_compressed``).
After a kill -9 the store rolls back to its last commit and the build replays the
journaled episodes instead of regenerating them, so no finished episode is lost; the files are deleted
once a commit covers them. Only arrays and JSON are stored (``allow_pickle=False``).
"""

from __future__ import annotations

import io
import json
import os
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_matt.dataset_builders.dataset_episode import DatasetEpisode
from lerobot_matt.dataset_builders.plan import EpisodeSpec

_PREFIX = "episode_"
_FRAME = "frame:"
_META = "meta_json"


_SUFFIX = ".npz.z"


def journal_path(journal_dir: Path, index: int) -> Path:
    return journal_dir / f"{_PREFIX}{index:06d}{_SUFFIX}"


def write_journal(journal_dir: Path, record: DatasetEpisode) -> Path:
    journal_dir.mkdir(parents=True, exist_ok=True)
    path = journal_path(journal_dir, record.spec.index)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    meta = json.dumps({"spec": record.spec.to_dict(), "provenance": record.provenance}, default=_plain)
    arrays: dict[str, Any] = {f"{_FRAME}{key}": values for key, values in record.frames.items()}
    arrays[_META] = np.array(meta)
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    with open(tmp, "wb") as fh:
        fh.write(zlib.compress(buffer.getbuffer(), 1))
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    return path


def read_journal(path: Path) -> DatasetEpisode:
    raw = zlib.decompress(path.read_bytes())
    with np.load(io.BytesIO(raw), allow_pickle=False) as data:
        meta = json.loads(str(data[_META]))
        frames = {key[len(_FRAME) :]: data[key] for key in data.files if key.startswith(_FRAME)}
    return DatasetEpisode(spec=EpisodeSpec(**meta["spec"]), frames=frames, provenance=meta["provenance"])


def journaled_indices(journal_dir: Path) -> set[int]:
    if not journal_dir.is_dir():
        return set()
    out = set()
    for path in journal_dir.glob(f"{_PREFIX}*{_SUFFIX}"):
        try:
            out.add(int(path.name[len(_PREFIX) : -len(_SUFFIX)]))
        except ValueError:
            continue
    return out


def prune_journal(journal_dir: Path, below: int, temporaries: bool = False) -> None:
    """Delete journal files of episodes ``< below`` (covered by a commit); with ``temporaries`` (only
    while no worker runs) also the half-written files a killed worker left."""
    if not journal_dir.is_dir():
        return
    for index in journaled_indices(journal_dir):
        if index < below:
            journal_path(journal_dir, index).unlink(missing_ok=True)
    if temporaries:
        for tmp in journal_dir.glob(".*.tmp"):
            tmp.unlink(missing_ok=True)


def _plain(value: object) -> object:
    if hasattr(value, "tolist"):
        return value.tolist()  # type: ignore[no-any-return]
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")
