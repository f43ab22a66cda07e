"""Project-wide test settings (one torch thread, offline Hub, headless matplotlib) and shared fixtures."""

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OMP_NUM_THREADS", "1")

try:
    import torch

    torch.set_num_threads(1)
except ImportError:  # the world-model tests do not need torch
    pass


@pytest.fixture
def build_tiny_dataset(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Callable[..., Path]:
    """``build(repo_id, **BuildConfig fields) -> root``: a small dataset under ``tmp_path / "ds"``.

    Defaults: one episode on a procedural plan. LeRobotDataset's Arrow cache goes under ``tmp_path`` too.
    """
    import datasets

    monkeypatch.setattr(datasets.config, "HF_DATASETS_CACHE", tmp_path / "hf_datasets_cache")

    def build(repo_id: str, **fields: Any) -> Path:
        from lerobot_matt.dataset_builders.builder import build_dataset
        from lerobot_matt.dataset_builders.config import BuildConfig

        root = tmp_path / "ds"
        config = BuildConfig(
            repo_id=repo_id, root=root, **({"maps": ("procedural",), "episodes": 1} | fields)
        )
        build_dataset(config, progress=False)
        return root

    return build
