"""The loader patch leaves other people's datasets alone, and ``LEROBOT_MATT_LOADER_PATCH`` turns it off."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from lerobot.datasets.dataset_reader import DatasetReader
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION, OBS_STATE

import lerobot_matt  # noqa: F401  (importing the plugin installs the patch)
from lerobot_matt.compat import loader_patch
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.sampling import training_delta_timestamps

from .conftest import load
from .test_loader_patch import _assert_identical

OTHER_REPO_ID = "someone_else/plain"
OTHER_DELTAS = {OBS_STATE: [-0.1, 0.0], ACTION: [0.0, 0.1, 0.2, 0.3]}


def _other_dataset(root: Path) -> Path:
    """A plain LeRobot dataset of another project: 1 episode, 10 frames, state and action only."""
    features = {
        OBS_STATE: {"dtype": "float32", "shape": (3,), "names": ["a", "b", "c"]},
        ACTION: {"dtype": "float32", "shape": (2,), "names": ["u", "v"]},
    }
    ds = LeRobotDataset.create(OTHER_REPO_ID, fps=10, features=features, root=root, use_videos=False)
    rng = np.random.default_rng(0)
    for _ in range(10):
        ds.add_frame(
            {
                OBS_STATE: rng.standard_normal(3).astype(np.float32),
                ACTION: rng.standard_normal(2).astype(np.float32),
                "task": "reach",
            }
        )
    ds.save_episode()
    ds.finalize()
    return root


def _load_other(root: Path, **kwargs: Any) -> LeRobotDataset:
    return LeRobotDataset(OTHER_REPO_ID, root=root, **kwargs)


class _Spy:
    def __init__(self, wrapped: Callable[..., Any]) -> None:
        self.wrapped = wrapped
        self.readers: list[Any] = []

    def __call__(self, reader: Any, *args: Any) -> Any:
        self.readers.append(reader)
        return self.wrapped(reader, *args)


def _forbid(name: str) -> Callable[..., Any]:
    def fail(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError(f"the fast path ({name}) ran")

    return fail


def _spy_originals(monkeypatch: pytest.MonkeyPatch) -> tuple[_Spy, _Spy]:
    get_item = _Spy(loader_patch._ORIGINAL_GET_ITEM)
    query = _Spy(loader_patch._ORIGINAL_QUERY)
    monkeypatch.setattr(loader_patch, "_ORIGINAL_GET_ITEM", get_item)
    monkeypatch.setattr(loader_patch, "_ORIGINAL_QUERY", query)
    return get_item, query


@pytest.mark.parametrize("deltas", [OTHER_DELTAS, None])
def test_other_datasets_load_through_lerobots_original_code(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, deltas: dict | None
) -> None:
    root = _other_dataset(tmp_path / "other")
    indices = [0, 1, 5, 9]
    try:
        loader_patch.remove()
        ds = _load_other(root, delta_timestamps=deltas)
        expected = [ds[i] for i in indices]
    finally:
        loader_patch.apply()
    assert loader_patch.is_installed()

    get_item, query = _spy_originals(monkeypatch)
    for name in ("_column_rows", "_base_row_view"):
        monkeypatch.setattr(loader_patch, name, _forbid(name))
    ds = _load_other(root, delta_timestamps=deltas)
    assert not loader_patch.is_project_reader(ds.reader)
    got = [ds[i] for i in indices]

    for a, b in zip(expected, got, strict=True):
        _assert_identical(a, b)
    # LeRobot's own get_item ran on the real reader (no proxy), once per sample ...
    assert get_item.readers == [ds.reader] * len(indices)
    # ... and so did its own delta query, with the whole query, whenever there are deltas.
    assert query.readers == ([ds.reader] * len(indices) if deltas else [])
    if deltas:
        assert got[0][f"{OBS_STATE}_is_pad"].tolist() == [True, False]
        assert got[0][ACTION].shape == (4, 2)


def test_other_datasets_pickle_without_the_plugin(tmp_path: Path) -> None:
    ds = _load_other(_other_dataset(tmp_path / "other"), delta_timestamps=OTHER_DELTAS)
    assert loader_patch.is_installed()
    reduced = ds.reader.__reduce_ex__(pickle.HIGHEST_PROTOCOL)
    assert reduced[0] is not loader_patch._rebuild_reader
    blob = pickle.dumps(ds)
    assert b"lerobot_matt" not in blob  # a spawned worker need not (and does not) import the plugin
    again = pickle.loads(blob)
    _assert_identical(again[3], ds[3])


def test_project_datasets_take_the_fast_path(
    built: Callable[..., BuildConfig], monkeypatch: pytest.MonkeyPatch
) -> None:
    config = built(episodes=1, max_steps=8)
    get_item, query = _spy_originals(monkeypatch)
    fast_keys: list[str] = []
    original_column_rows = loader_patch._column_rows

    def column_rows(table: Any, key: str, rows: Any) -> Any:
        fast_keys.append(key)
        return original_column_rows(table, key, rows)

    monkeypatch.setattr(loader_patch, "_column_rows", column_rows)
    ds = load(config.root, delta_timestamps=training_delta_timestamps())
    assert loader_patch.is_project_reader(ds.reader)
    ds[5]
    # LeRobot's get_item runs on the proxy whose base row skips the delta keys; the fast query answers
    # every delta key itself, so LeRobot's query is never reached.
    assert len(get_item.readers) == 1 and isinstance(get_item.readers[0], loader_patch._ReaderProxy)
    assert sorted(fast_keys) == sorted(training_delta_timestamps())
    assert query.readers == []
    assert ds.reader.__reduce_ex__(pickle.HIGHEST_PROTOCOL)[0] is loader_patch._rebuild_reader


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (None, True),
        ("", True),
        ("1", True),
        ("on", True),
        ("True", True),
        ("yes", True),
        ("0", False),
        ("off", False),
        ("false", False),
        (" OFF ", False),
        ("No", False),
    ],
)
def test_env_values(value: str | None, expected: bool) -> None:
    environ = {} if value is None else {loader_patch.ENV_VAR: value}
    assert loader_patch.enabled_by_env(environ) is expected


@pytest.mark.parametrize("value", ["maybe", "2", "disable"])
def test_unknown_env_value_raises_naming_the_variable(value: str, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match=rf"LEROBOT_MATT_LOADER_PATCH='{value}'"):
        loader_patch.enabled_by_env({loader_patch.ENV_VAR: value})
    monkeypatch.setenv(loader_patch.ENV_VAR, value)
    with pytest.raises(ValueError, match="LEROBOT_MATT_LOADER_PATCH"):
        loader_patch.install_from_env()
    assert loader_patch.is_installed()  # the error changed nothing


def test_install_from_env_off_leaves_lerobot_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(loader_patch.ENV_VAR, "off")
    try:
        loader_patch.remove()
        assert loader_patch.install_from_env() is False
        assert DatasetReader._query_hf_dataset is loader_patch._ORIGINAL_QUERY
        assert DatasetReader.get_item is loader_patch._ORIGINAL_GET_ITEM
        assert "__reduce_ex__" not in vars(DatasetReader)
    finally:
        loader_patch.apply()
    monkeypatch.setenv(loader_patch.ENV_VAR, "on")
    assert loader_patch.install_from_env() is True


PROBE = """
import sys
from lerobot.datasets.dataset_reader import DatasetReader as R
names = ("_query_hf_dataset", "get_item", "__reduce_ex__")
before = {n: vars(R).get(n) for n in names}
import lerobot_matt
from lerobot_matt.compat import loader_patch as lp
assert "lerobot_matt.compat.loader_patch" in sys.modules
after = {n: vars(R).get(n) for n in names}
print("UNTOUCHED", all(before[n] is after[n] for n in names), lp.is_installed(),
      lp._ORIGINAL_QUERY is before["_query_hf_dataset"], lp._ORIGINAL_GET_ITEM is before["get_item"])
"""


def _import_plugin_with(value: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, loader_patch.ENV_VAR: value}
    return subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=300, env=env)


def test_env_off_import_leaves_lerobots_functions_untouched() -> None:
    out = _import_plugin_with("0")
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[-5:] == ["UNTOUCHED", "True", "False", "True", "True"]


def test_env_invalid_import_fails_naming_the_variable() -> None:
    out = _import_plugin_with("sometimes")
    assert out.returncode != 0
    assert "ValueError: LEROBOT_MATT_LOADER_PATCH='sometimes'" in out.stderr
