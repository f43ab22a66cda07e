"""Expiry of ``lerobot_matt/compat/fast_write.py``: LeRobot's own ``save_episode`` still does each piece of
work the builder's writer skips (nothing is timed: each test watches the step itself)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import datasets
import datasets.arrow_dataset as hf_arrow_dataset
import lerobot.datasets.dataset_writer as lerobot_writer
import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_matt.dataset_builders.dataset_episode import DatasetEpisode
from lerobot_matt.dataset_builders.features import EGO_CHANNELS, OBS_EGO_MAP, dataset_features
from lerobot_matt.dataset_builders.plan import EpisodeSpec
from lerobot_matt.dataset_builders.synthetic import synthetic_episode

from .conftest import N_SLOTS, REPO_ID

FILE = "lerobot_matt/compat/fast_write.py"


def _episode() -> DatasetEpisode:
    return synthetic_episode(
        EpisodeSpec(0, "frontier", "frontier exploration", "procedural", 1, 2, 8), N_SLOTS
    )


def _save_one_episode_with_lerobot(root: Path) -> None:
    """LeRobot's own ``save_episode`` of one of our episodes (no image or video feature)."""
    ds = LeRobotDataset.create(
        REPO_ID, fps=10, features=dataset_features(N_SLOTS), root=root, use_videos=False, video_backend="pyav"
    )
    assert not ds.meta.image_keys and not ds.meta.video_keys
    record = _episode()
    for t in range(record.length):
        ds.add_frame(record.frame(t))
    ds.save_episode()
    ds.finalize()


def _counting(monkeypatch: pytest.MonkeyPatch, owner: Any, name: str) -> list[Any]:
    calls: list[Any] = []
    original = getattr(owner, name)

    def counted(*args: Any, **kwargs: Any) -> Any:
        calls.append(args)
        return original(*args, **kwargs)

    monkeypatch.setattr(owner, name, counted)
    return calls


def test_save_episode_still_maps_every_row_for_images_it_does_not_have(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    embeds = _counting(monkeypatch, lerobot_writer, "embed_images")
    maps = _counting(monkeypatch, datasets.Dataset, "map")
    _save_one_episode_with_lerobot(tmp_path / "ds")
    assert embeds and maps, (
        "upstream fixed it: save_episode no longer runs embed_images' per-row map on a dataset without "
        f"images: delete the embed_images bypass from {FILE}"
    )


def test_save_episode_still_hashes_the_episode_table(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert datasets.is_caching_enabled()  # with caching off datasets draws a random fingerprint itself
    hashes = _counting(monkeypatch, hf_arrow_dataset, "generate_fingerprint")
    _save_one_episode_with_lerobot(tmp_path / "ds")
    assert hashes, (
        "upstream fixed it: save_episode no longer hashes the in-memory episode table "
        f"(datasets.arrow_dataset.generate_fingerprint): delete the fingerprint bypass from {FILE}"
    )


def test_lerobots_episode_statistics_of_the_ego_map_are_still_not_per_channel() -> None:
    features = dataset_features(N_SLOTS)
    codes = _episode().frames[OBS_EGO_MAP]
    stats = lerobot_writer.compute_episode_stats({OBS_EGO_MAP: codes}, {OBS_EGO_MAP: features[OBS_EGO_MAP]})
    shape = np.asarray(stats[OBS_EGO_MAP]["mean"]).shape
    assert shape != (EGO_CHANNELS, 1, 1), (
        "upstream fixed it: compute_episode_stats reduces a (C, H, W) array feature per channel: the "
        f"workers' statistics are only a speed-up now; drop the precomputed statistics from {FILE} "
        "unless the builder's throughput still needs them"
    )
