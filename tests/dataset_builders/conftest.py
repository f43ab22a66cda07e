"""Factories for small synthetic builds; every dataset and the ``datasets`` Arrow cache live in tmp_path."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import datasets
import gymnasium as gym
import numpy as np
import pyarrow as pa
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt._registration import GYM_ID
from lerobot_matt.dataset_builders.builder import build_dataset
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.experts import make_expert
from lerobot_matt.dataset_builders.experts.expert_view import ExpertView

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


def replay_first_episode(
    ds: LeRobotDataset,
    row: dict[str, Any],
    execute: Callable[[int, dict[str, np.ndarray], gym.Env, np.ndarray], np.ndarray],
) -> gym.Env:
    """Rebuild the env of the dataset's first episode from its provenance ``row`` and replay it.

    At every step the stored state must be the env's and the stored action the expert's clean label at
    that state; ``execute(t, obs, env, label)`` gives the action the env then executes (the label plus
    DART noise, or the DAgger driver's). Returns the env, after the episode's last step.
    """
    env = gym.make(GYM_ID, **{k: v for k, v in row["env_kwargs"].items() if k != "reset_options"})
    obs, _ = env.reset(seed=row["episode_seed"], options=row["env_kwargs"].get("reset_options"))
    u = env.unwrapped
    expert = make_expert(row["expert"])
    expert.reset(u.occupancy, u.params, np.random.default_rng(row["episode_seed"]))
    for t in range(row["length"]):
        frame = ds[t]
        np.testing.assert_array_equal(frame[OBS_STATE].numpy(), obs["agent_pos"])
        label = np.asarray(expert.act(ExpertView.from_world_state(u.world_state)), dtype=np.float32)
        np.testing.assert_array_equal(frame[ACTION].numpy(), label)
        obs, *_ = env.step(execute(t, obs, env, label))
    return env
