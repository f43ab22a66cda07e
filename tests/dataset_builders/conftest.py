"""Factories for small synthetic builds; every dataset and the ``datasets`` Arrow cache live in tmp_path."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import datasets
import numpy as np
import pyarrow as pa
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_matt.dataset_builders.builder import build_dataset
from lerobot_matt.dataset_builders.config import BuildConfig

REPO_ID = "tester/matt_synthetic"
MAPS_DIR = Path(__file__).resolve().parents[2] / ".." / "shared" / "maps"


@pytest.fixture(autouse=True)
def _arrow_cache_in_tmp(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    # Dataset.from_parquet converts to Arrow files in the datasets cache: keep them out of $HOME.
    if "experts" in request.node.path.parts:  # the experts' tests (another owner) write no datasets
        return
    tmp_path: Path = request.getfixturevalue("tmp_path")
    monkeypatch.setattr(datasets.config, "HF_DATASETS_CACHE", tmp_path / "hf_datasets_cache")
    monkeypatch.setenv("HF_LEROBOT_HOME", str(tmp_path / "hf_lerobot_home"))


@pytest.fixture
def make_config(tmp_path: Path) -> Callable[..., BuildConfig]:
    def factory(name: str = "ds", **overrides: Any) -> BuildConfig:
        fields: dict[str, Any] = {
            "repo_id": REPO_ID,
            "root": tmp_path / name,
            "maps": ("procedural",),
            "experts": ("frontier", "uncertainty", "time"),
            "episodes": 4,
            "max_steps": 12,
            "workers": 1,
            "seed": 7,
            "source": "synthetic",
            "checkpoint_every": 2,
        }
        fields.update(overrides)
        return BuildConfig(**fields)

    return factory


@pytest.fixture
def built(make_config: Callable[..., BuildConfig]) -> Callable[..., BuildConfig]:
    """Build a synthetic dataset and return its config."""

    def factory(name: str = "ds", **overrides: Any) -> BuildConfig:
        config = make_config(name, **overrides)
        build_dataset(config, progress=False)
        return config

    return factory


def load(root: Path, **kwargs: Any) -> LeRobotDataset:
    return LeRobotDataset(REPO_ID, root=root, video_backend="pyav", **kwargs)


def data_table(root: Path) -> pa.Table:
    """All frames of a dataset as one Arrow table (every column, in index order)."""
    table = load(root).hf_dataset.data.table
    return table.sort_by("index")


def assert_same_frames(root_a: Path, root_b: Path) -> None:
    a, b = data_table(root_a), data_table(root_b)
    assert a.column_names == b.column_names
    assert a.num_rows == b.num_rows
    for name in a.column_names:
        assert a.column(name).equals(b.column(name)), f"column {name} differs"


def episode_lengths(root: Path) -> list[int]:
    meta = load(root).meta
    return [int(meta.episodes[i]["length"]) for i in range(meta.total_episodes)]


def as_numpy(column: Any) -> np.ndarray:
    return np.asarray(column.to_pylist())
