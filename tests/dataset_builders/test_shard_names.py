"""What only names where a build lives (repo id, folder, the folder of its map files) is not its recipe:
shards with their own repo ids or map folders merge, and a resume may rename the dataset; any setting
that changes the episodes is still refused."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from lerobot_matt.dataset_builders.builder import BuildInterrupted, build_dataset
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.merge_datasets import MergeError, merge_shards
from lerobot_matt.dataset_builders.provenance import BUILD_META
from lerobot_matt.dataset_builders.store import STATE_DIR, BuildStateError, DatasetStore

from .conftest import assert_same_frames

EPISODES = 4
MERGED = "tester/matt_merged"


def _meta(root: Path) -> dict[str, Any]:
    meta: dict[str, Any] = json.loads((root / BUILD_META).read_text())
    return meta


def _plan_png(path: Path, wall_column: int) -> Path:
    free = np.full((64, 64), 255, np.uint8)
    free[:, wall_column] = 0
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(free).save(path)
    return path


def test_shards_with_their_own_repo_ids_and_map_folders_merge(
    built: Callable[..., BuildConfig], tmp_path: Path
) -> None:
    # The docs' recipe: machine I pushes USER/matt_experts-shardI, and keeps the floor plan where it likes.
    maps = [_plan_png(tmp_path / f"machine{i}" / "plan.png", wall_column=20) for i in range(2)]
    parts = [
        built(
            f"shard{i}",
            repo_id=f"tester/matt_experts-shard{i}",
            maps=(str(maps[i]),),
            episodes=EPISODES,
            shard=f"{i}/2",
        )
        for i in range(2)
    ]
    full = built("full", maps=(str(maps[0]),), episodes=EPISODES)
    out = tmp_path / "merged"
    summary = merge_shards([p.root for p in parts], MERGED, out)
    assert summary.episodes == EPISODES
    assert_same_frames(out, full.root)
    meta = _meta(out)
    assert [s["repo_id"] for s in meta["merged"]["shards"]] == [p.repo_id for p in parts]
    assert [s["root"] for s in meta["merged"]["shards"]] == [str(p.root) for p in parts]
    assert meta["recipe"] == _meta(full.root)["recipe"]  # equals the unsharded build, whatever its name
    card = (out / "README.md").read_text()
    assert "`tester/matt_experts-shard0`" in card and "`tester/matt_experts-shard1`" in card

    # Another floor plan under the same file name is another recipe.
    other_map = _plan_png(tmp_path / "machine2" / "plan.png", wall_column=40)
    other = built("other", maps=(str(other_map),), episodes=EPISODES, shard="1/2")
    with pytest.raises(MergeError, match=r"shard 1/2\) was built with other settings than .*shard0: maps$"):
        merge_shards([parts[0].root, other.root], MERGED, tmp_path / "refused")
    assert not (tmp_path / "refused").exists()


def _interrupted(make_config: Callable[..., BuildConfig], monkeypatch: pytest.MonkeyPatch) -> BuildConfig:
    config = make_config("killed", repo_id="tester/first_name", episodes=EPISODES, checkpoint_every=1)
    original = DatasetStore.write
    calls = {"n": 0}

    def write_then_interrupt(self: DatasetStore, record: Any) -> None:
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        original(self, record)

    monkeypatch.setattr(DatasetStore, "write", write_then_interrupt)
    with pytest.raises(BuildInterrupted, match=f"2 of {EPISODES} episodes"):
        build_dataset(config, progress=False)
    monkeypatch.setattr(DatasetStore, "write", original)
    return config


def test_resume_may_rename_the_dataset_but_not_change_its_recipe(
    make_config: Callable[..., BuildConfig],
    built: Callable[..., BuildConfig],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    config = _interrupted(make_config, monkeypatch)
    # A folder started before repo_id left the recipe recorded it there: it resumes all the same.
    state_path = config.root / STATE_DIR / "checkpoint" / "state.json"
    state = json.loads(state_path.read_text())
    state["recipe"] = {"repo_id": config.repo_id, **state["recipe"]}
    state_path.write_text(json.dumps(state))
    with pytest.raises(BuildStateError, match=r"other settings \(seed\)"):
        build_dataset(replace(config, resume=True, seed=8), progress=False)

    renamed = replace(config, resume=True, repo_id="tester/second_name")
    summary = build_dataset(renamed, progress=False)
    assert (summary.episodes, summary.repo_id) == (EPISODES, "tester/second_name")
    assert _meta(config.root)["build_config"]["repo_id"] == "tester/second_name"
    reference = built("reference", episodes=EPISODES)
    assert_same_frames(config.root, reference.root)
    # A complete folder: --resume under yet another name does nothing; another recipe is refused.
    again = build_dataset(replace(renamed, repo_id="tester/third_name"), progress=False)
    assert again.new_episodes == 0
    with pytest.raises(BuildStateError, match="complete dataset built with other settings"):
        build_dataset(replace(renamed, max_steps=5), progress=False)
