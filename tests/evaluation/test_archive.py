"""``episodes.npz``: a real short run's episodes come back field for field (arrays bit-exact), and nothing
in a run folder is ever unpickled (crafted files, old ``episodes.pkl``)."""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import pickle
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from lerobot_matt.envs.world import FloorPlanParams, generate_floor_plan
from lerobot_matt.evaluation.archive import ARCHIVE, LEGACY_ARCHIVE, load_archive, save_archive
from lerobot_matt.evaluation.config import EvaluateConfig, EvaluationInputError, parse_methods
from lerobot_matt.evaluation.episode_metrics import EpisodeResult
from lerobot_matt.evaluation.merge_results import merge_runs
from lerobot_matt.evaluation.runner import EvaluationOutput, evaluate


class _MakeDir:
    """Unpickling this creates ``path``: the stand-in for arbitrary code in a crafted file."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self) -> tuple[object, tuple[str, int, bool]]:
        return os.makedirs, (self.path, 0o777, True)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, EvaluationOutput]:
    root = tmp_path_factory.mktemp("archive")
    occ = generate_floor_plan(
        np.random.default_rng(2),
        FloorPlanParams(min_side=320, max_side=380, min_room_px=110, max_room_px=240),
    )
    Image.fromarray(np.where(occ.free, 255, 0).astype(np.uint8)).save(root / "map.png")
    out_dir = root / "run"
    cfg = EvaluateConfig(
        map_spec=str(root / "map.png"),
        methods=parse_methods("stationary,frontier"),
        seeds=(3, 4),
        max_steps=30,
        out_dir=out_dir,
        n_snapshots=2,
        progress=False,
    )
    return out_dir, evaluate(cfg)


def _same(a: Any, b: Any, where: str) -> None:
    """Exact equality: arrays by dtype, shape and bytes (NaN payloads included), floats by their bits."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            _same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), where
        assert (a.dtype, a.shape) == (b.dtype, b.shape), where
        assert a.tobytes() == b.tobytes(), where
    elif isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), where
        for key in a:
            _same(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, list | tuple):
        assert type(a) is type(b) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, float):
        assert isinstance(b, float) and struct.pack("<d", a) == struct.pack("<d", b), f"{where}: {a} != {b}"
    else:
        assert type(a) is type(b) and a == b, f"{where}: {a!r} != {b!r}"


def _raw(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _write_raw(path: Path, arrays: dict[str, np.ndarray]) -> None:
    buf = io.BytesIO()
    np.savez(buf, **arrays)  # type: ignore[arg-type]
    path.write_bytes(buf.getvalue())


def _header(arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    header: dict[str, Any] = json.loads(arrays["header"].tobytes().decode())
    return header


def _with_header(arrays: dict[str, np.ndarray], header: dict[str, Any]) -> dict[str, np.ndarray]:
    return {**arrays, "header": np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)}


def test_a_real_run_round_trips_exactly(run: tuple[Path, EvaluationOutput], tmp_path: Path) -> None:
    out_dir, output = run
    assert (out_dir / ARCHIVE).is_file() and not (out_dir / LEGACY_ARCHIVE).exists()
    loaded = load_archive(out_dir)
    results = output.episodes
    # The run holds what makes exactness non-trivial: snapshots (bool maps), NaN in the float dicts.
    assert len(results) == 4 and sum(len(r.snapshots) for r in results) == 4
    assert {s.known.dtype for r in results for s in r.snapshots} == {np.dtype(bool)}
    assert any(math.isnan(v) for r in results for v in [*r.paper.values(), *r.behaviour.values()])
    _same(list(results), loaded.results, "results")
    assert loaded.methods == ("stationary", "frontier")
    assert loaded.meta == json.loads((out_dir / "results.json").read_text())["meta"]
    # What was loaded saves and loads again unchanged.
    save_archive(tmp_path, loaded.methods, loaded.results, loaded.meta)
    _same(loaded.results, load_archive(tmp_path).results, "again")


def test_a_result_field_missing_from_the_archive_fails_the_round_trip() -> None:
    # Guards the test above: every EpisodeResult field must be one the archive writes.
    names = {f.name for f in dataclasses.fields(EpisodeResult)}
    assert names == {
        "method", "seed", "episode", "n_targets", "paper", "reference_episode", "reference_targets",
        "behaviour", "nll_paper", "nll_reference", "n_detected", "pose", "wall_s", "snapshots",
    }  # fmt: skip


def test_bad_archives_name_the_file(run: tuple[Path, EvaluationOutput], tmp_path: Path) -> None:
    good = _raw(run[0] / ARCHIVE)
    path = tmp_path / ARCHIVE

    header = _header(good)
    _write_raw(path, _with_header(good, {**header, "format_version": 1}))
    with pytest.raises(ValueError, match=rf"{path}: format version 1, this code reads 2"):
        load_archive(tmp_path)

    _write_raw(path, _with_header(good, {**header, "format": "other"}))
    with pytest.raises(ValueError, match=r"not a lerobot-matt-episodes archive"):
        load_archive(tmp_path)

    episodes = [dict(e) for e in header["episodes"]]
    del episodes[1]["seed"]
    _write_raw(path, _with_header(good, {**header, "episodes": episodes}))
    with pytest.raises(ValueError, match=r"episode 1 lacks the field 'seed'"):
        load_archive(tmp_path)

    episodes = [dict(e) for e in header["episodes"]]
    episodes[0]["n_targets"] = "3"
    _write_raw(path, _with_header(good, {**header, "episodes": episodes}))
    with pytest.raises(ValueError, match=r"episode 0 field 'n_targets' is '3'"):
        load_archive(tmp_path)

    snapshot_key = next(k for k in good if k.endswith(".s1.mu"))
    _write_raw(path, {k: v for k, v in good.items() if k != snapshot_key})
    with pytest.raises(ValueError, match=rf"lacks the array '{snapshot_key}'"):
        load_archive(tmp_path)

    _write_raw(path, {k: v for k, v in good.items() if k != "header"})
    with pytest.raises(ValueError, match=r"lacks the array 'header'"):
        load_archive(tmp_path)

    _write_raw(path, {**good, "e9.pose": np.zeros(3)})
    with pytest.raises(ValueError, match=r"'e9.pose'.* belong to no episode"):
        load_archive(tmp_path)

    blob = (run[0] / ARCHIVE).read_bytes()
    path.write_bytes(blob[: len(blob) // 2])
    with pytest.raises(ValueError, match=rf"{path} is not a readable episodes.npz archive"):
        load_archive(tmp_path)

    path.write_text("episode,method\n0,stationary\n")
    with pytest.raises(ValueError, match=rf"{path} is not a readable"):
        load_archive(tmp_path)

    np.save(path.with_suffix(".npy"), np.zeros(3))
    path.write_bytes(path.with_suffix(".npy").read_bytes())
    with pytest.raises(ValueError, match=r"not an npz archive"):
        load_archive(tmp_path)


def test_crafted_pickles_are_never_loaded(run: tuple[Path, EvaluationOutput], tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    payload = pickle.dumps(_MakeDir(marker))
    pickle.loads(payload)  # the payload is live
    assert marker.exists()
    marker.rmdir()

    folder = tmp_path / "run"
    folder.mkdir()
    (folder / ARCHIVE).write_bytes(payload)  # a pickle under the archive's name
    with pytest.raises(ValueError, match=r"is not a readable"):
        load_archive(folder)

    # An object array (stored pickled inside the npz) among the episode arrays.
    good = _raw(run[0] / ARCHIVE)
    buf = io.BytesIO()
    np.savez(buf, **{**good, "e0.pose": np.array([_MakeDir(marker)], dtype=object)})  # type: ignore[arg-type]
    (folder / ARCHIVE).write_bytes(buf.getvalue())
    with pytest.raises(ValueError, match=r"is not a readable"):
        load_archive(folder)
    assert not marker.exists()


def test_an_old_pickled_archive_is_refused_without_unpickling(
    run: tuple[Path, EvaluationOutput], tmp_path: Path
) -> None:
    marker = tmp_path / "ran"
    old = tmp_path / "old_run"
    old.mkdir()
    (old / LEGACY_ARCHIVE).write_bytes(pickle.dumps(_MakeDir(marker)))
    with pytest.raises(ValueError, match=r"episodes.pkl is a pickled archive .* re-run the evaluation"):
        load_archive(old)
    with pytest.raises(EvaluationInputError, match=r"re-run the evaluation there to write episodes.npz"):
        merge_runs([run[0], old], tmp_path / "merged")
    assert not marker.exists()
