"""Factories for the expiry tests: small datasets of this project's features, written in-process under
``tmp_path``, and LeRobot's own code with a compat patch taken out for one test."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import datasets
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_matt.compat.fast_write import fast_save_episode
from lerobot_matt.dataset_builders.dataset_episode import with_stats
from lerobot_matt.dataset_builders.features import dataset_features
from lerobot_matt.dataset_builders.plan import EpisodeSpec
from lerobot_matt.dataset_builders.synthetic import synthetic_episode

REPO_ID = "tester/matt_compat"
N_SLOTS = 6
_EXPERTS = [("frontier", "frontier exploration"), ("time", "time-based hybrid")]


@pytest.fixture(autouse=True)
def _arrow_cache_in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Dataset.from_parquet converts to Arrow files in the datasets cache: keep them out of $HOME.
    monkeypatch.setattr(datasets.config, "HF_DATASETS_CACHE", tmp_path / "hf_datasets_cache")
    monkeypatch.setenv("HF_LEROBOT_HOME", str(tmp_path / "hf_lerobot_home"))


@pytest.fixture
def matt_dataset(tmp_path: Path) -> Callable[..., Path]:
    """``make(name, episodes, length, sessions) -> root``: a dataset with our features (ego map, targets,
    mask; per-channel ego-map statistics) written the way the builder writes it. ``sessions`` > 1 closes
    and resumes the writer in between, as the builder's checkpoints do, so the dataset gets one data
    file and one episode-metadata file per session."""

    def make(name: str = "ds", episodes: int = 2, length: int = 12, sessions: int = 1) -> Path:
        root = tmp_path / name
        features = dataset_features(N_SLOTS)
        per_session = -(-episodes // sessions)
        index = 0
        for session in range(sessions):
            if session == 0:
                ds = LeRobotDataset.create(
                    REPO_ID, fps=10, features=features, root=root, use_videos=False, video_backend="pyav"
                )
            else:
                ds = LeRobotDataset.resume(REPO_ID, root=root, video_backend="pyav")
            for _ in range(min(per_session, episodes - index)):
                expert, task = _EXPERTS[index % len(_EXPERTS)]
                spec = EpisodeSpec(index, expert, task, "procedural", 100 + index, 1000 + index, length)
                record = with_stats(synthetic_episode(spec, N_SLOTS), features)
                for t in range(record.length):
                    ds.add_frame(record.frame(t))
                fast_save_episode(ds, record.stats)
                index += 1
            ds.finalize()
        return root

    return make


def load(root: Path, **kwargs: Any) -> LeRobotDataset:
    return LeRobotDataset(REPO_ID, root=root, video_backend="pyav", **kwargs)


@pytest.fixture
def unpatched() -> Iterator[Callable[[ModuleType], None]]:
    """``take_out(module)``: ``module.remove()`` for this test; what was installed is installed again
    after it, whatever the test did."""
    taken: list[tuple[ModuleType, bool]] = []

    def take_out(module: ModuleType) -> None:
        taken.append((module, module.is_installed()))
        module.remove()

    yield take_out
    for module, was_installed in reversed(taken):
        if was_installed:
            module.apply()
        else:
            module.remove()
