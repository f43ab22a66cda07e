"""Two shards built separately, merged with LeRobot's aggregation, equal one unsharded build."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lerobot_matt.cli.main import main
from lerobot_matt.dataset_builders.builder import BuildInterrupted, build_dataset
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.merge_datasets import MergeError, merge_shards
from lerobot_matt.dataset_builders.provenance import BUILD_META, EPISODES_META, read_jsonl
from lerobot_matt.dataset_builders.store import DatasetStore

from .conftest import data_table, load
from .test_hub import FakeHub

EPISODES = 5  # shard 0/2 holds plan indices 0..1, shard 1/2 holds 2..4
MERGED = "tester/matt_merged"


@pytest.fixture
def shards(built: Callable[..., BuildConfig]) -> tuple[BuildConfig, list[BuildConfig]]:
    full = built("full", episodes=EPISODES)
    parts = [built(f"shard{i}", episodes=EPISODES, shard=f"{i}/2") for i in range(2)]
    return full, parts


def _stats(root: Path) -> dict[str, Any]:
    stats: dict[str, Any] = json.loads((root / "meta" / "stats.json").read_text())
    return stats


def test_merged_shards_equal_the_unsharded_build(
    shards: tuple[BuildConfig, list[BuildConfig]], tmp_path: Path
) -> None:
    full, parts = shards
    out = tmp_path / "merged"
    # Given in reverse order: the merge orders the shards itself.
    summary = merge_shards([parts[1].root, parts[0].root], MERGED, out)
    assert (summary.shards, summary.episodes) == (2, EPISODES)

    merged_ds, full_ds = load(out), load(full.root)
    assert merged_ds.meta.total_episodes == EPISODES
    assert merged_ds.meta.total_frames == full_ds.meta.total_frames
    # The plan index of every merged episode maps it to the unsharded one (here the order is the same).
    rows = read_jsonl(out / EPISODES_META)
    plan_to_merged = {row["index"]: row["episode_index"] for row in rows}
    assert plan_to_merged == {i: i for i in range(EPISODES)}
    a, b = data_table(out), data_table(full.root)
    assert a.column_names == b.column_names
    for name in a.column_names:
        assert a.column(name).equals(b.column(name)), f"column {name} differs"
    assert a.schema == b.schema  # same Arrow types (fixed-size lists, Array2D/3D) as LeRobot's writer
    for plan_index, episode in plan_to_merged.items():  # and per episode through LeRobotDataset
        lo, hi = (
            int(full_ds.meta.episodes[plan_index][k]) for k in ("dataset_from_index", "dataset_to_index")
        )
        mlo = int(merged_ds.meta.episodes[episode]["dataset_from_index"])
        for t in (0, hi - lo - 1):
            x, y = full_ds[lo + t], merged_ds[mlo + t]
            assert x["task"] == y["task"]
            for key in ("observation.state", "observation.targets", "observation.ego_map", "action"):
                assert np.array_equal(x[key].numpy(), y[key].numpy()), (plan_index, t, key)

    sa, sb = _stats(out), _stats(full.root)
    assert sorted(sa) == sorted(sb)
    for key in sb:
        assert sorted(sa[key]) == sorted(sb[key]), key
        for stat in sb[key]:
            np.testing.assert_allclose(
                np.asarray(sa[key][stat], float), np.asarray(sb[key][stat], float), rtol=1e-6, atol=1e-9
            )


def test_merged_provenance_describes_the_merged_set(
    shards: tuple[BuildConfig, list[BuildConfig]], tmp_path: Path
) -> None:
    full, parts = shards
    out = tmp_path / "merged"
    merge_shards([p.root for p in parts], MERGED, out)
    meta = json.loads((out / BUILD_META).read_text())
    full_meta = json.loads((full.root / BUILD_META).read_text())
    assert meta["complete"] and meta["episodes"] == EPISODES
    assert meta["frames"] == full_meta["frames"]
    assert meta["build_config"]["shard"] is None and meta["build_config"]["repo_id"] == MERGED
    assert meta["recipe"] == full_meta["recipe"]  # the unsharded build it equals
    assert "--shard" not in meta["rebuild"] and "--episodes 5" in meta["rebuild"]
    assert meta["episodes_per_expert_and_map"] == full_meta["episodes_per_expert_and_map"]
    shards_meta = meta["merged"]["shards"]
    assert [s["shard"] for s in shards_meta] == ["0/2", "1/2"]
    assert [s["episodes"] for s in shards_meta] == [2, 3]
    assert [s["plan_indices"] for s in shards_meta] == [[0, 1], [2, 4]]
    assert meta["merged"]["tool"] == "lerobot.datasets.aggregate.aggregate_datasets"
    card = (out / "README.md").read_text()
    assert "Merged** from 2 shards" in card and "| 1/2 |" in card and "2..4" in card


def test_merge_refuses_incomplete_sets_and_mixed_recipes(
    shards: tuple[BuildConfig, list[BuildConfig]], built: Callable[..., BuildConfig], tmp_path: Path
) -> None:
    full, parts = shards
    with pytest.raises(MergeError, match=r"shard\(s\) 1/2 missing"):
        merge_shards([parts[0].root], MERGED, tmp_path / "m1")
    with pytest.raises(MergeError, match=r"shard\(s\) 0/2 given more than once"):
        merge_shards([parts[0].root, parts[0].root, parts[1].root], MERGED, tmp_path / "m2")
    with pytest.raises(MergeError, match="not built with --shard"):
        merge_shards([full.root, parts[1].root], MERGED, tmp_path / "m3")
    other = built("other", episodes=EPISODES, shard="1/2", seed=8)
    with pytest.raises(MergeError, match=r"other settings .*seed"):
        merge_shards([parts[0].root, other.root], MERGED, tmp_path / "m4")
    assert not any((tmp_path / f"m{i}").exists() for i in range(1, 5))


def test_resume_works_per_shard(
    make_config: Callable[..., BuildConfig],
    built: Callable[..., BuildConfig],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    reference = built("ref", episodes=EPISODES, shard="1/2")
    config = make_config("killed", episodes=EPISODES, shard="1/2", checkpoint_every=1)
    original = DatasetStore.write
    calls = {"n": 0}

    def write_then_interrupt(self: DatasetStore, record: Any) -> None:
        calls["n"] += 1
        if calls["n"] == 2:  # plan index 2 is committed; the worker has journaled 3 (and maybe 4)
            raise KeyboardInterrupt
        original(self, record)

    monkeypatch.setattr(DatasetStore, "write", write_then_interrupt)
    with pytest.raises(BuildInterrupted, match="1 of 3 episodes"):
        build_dataset(config, progress=False)
    monkeypatch.setattr(DatasetStore, "write", original)
    summary = build_dataset(replace(config, resume=True), progress=False)
    assert (summary.episodes, summary.new_episodes) == (3, 2)
    assert summary.replayed_episodes >= 1  # journaled under their plan indices 3 (and 4), replayed
    a, b = data_table(config.root), data_table(reference.root)
    for name in a.column_names:
        assert a.column(name).equals(b.column(name)), f"column {name} differs"
    assert [r["index"] for r in read_jsonl(config.root / EPISODES_META)] == [2, 3, 4]


def test_hub_recipe_download_merge_push(
    shards: tuple[BuildConfig, list[BuildConfig]],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """`merge-datasets --from-hub A B --push-to-hub` with the Hub intercepted at huggingface_hub."""
    _, parts = shards
    published = {f"tester/matt_shard{i}": p.root for i, p in enumerate(parts)}  # what each machine pushed
    downloads: list[str] = []

    def snapshot_download(repo_id: str, *, repo_type: str, local_dir: Path, **kw: Any) -> str:
        assert repo_type == "dataset"
        downloads.append(repo_id)
        shutil.copytree(published[repo_id], local_dir)
        return str(local_dir)

    monkeypatch.setattr("huggingface_hub.snapshot_download", snapshot_download)
    hub = FakeHub(tmp_path / "hub")
    hub.folder.mkdir()
    hub.install(monkeypatch)
    out = tmp_path / "merged"
    code = main(
        ["merge-datasets", "--repo-id", MERGED, "--root", str(out), "--from-hub", *published, "--push-to-hub"]
    )
    assert code == 0, capsys.readouterr().err
    assert sorted(downloads) == sorted(published)
    assert (tmp_path / "merged.shards" / "tester" / "matt_shard1" / BUILD_META).is_file()
    assert "meta/matt_build.json" in hub.uploaded and "meta/matt_episodes.jsonl" in hub.uploaded
    assert json.loads((hub.folder / BUILD_META).read_text())["merged"]["shards"][1]["shard"] == "1/2"
    assert "Merged** from 2 shards" in (hub.folder / "README.md").read_text()
