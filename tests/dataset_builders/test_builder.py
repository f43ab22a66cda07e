import json
from collections.abc import Callable

import numpy as np
import pytest
import torch
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.dataset_builders.builder import build_dataset
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.features import (
    NEXT_DONE,
    OBS_EGO_MAP,
    OBS_TARGET_MASK,
    OBS_TARGETS,
    decode_ego_map,
    decode_ego_map_np,
)
from lerobot_matt.dataset_builders.plan import make_plan
from lerobot_matt.dataset_builders.provenance import BUILD_META, EPISODES_META, read_jsonl
from lerobot_matt.dataset_builders.store import STATE_DIR, BuildStateError
from lerobot_matt.dataset_builders.synthetic import synthetic_episode

from .conftest import assert_same_frames, episode_lengths, load


def test_build_writes_a_loadable_dataset_with_the_contract_features(
    built: Callable[..., BuildConfig],
) -> None:
    config = built(episodes=5, max_steps=9)
    ds = load(config.root)
    assert ds.meta.total_episodes == 5 and len(ds) == 45
    assert ds.fps == 10
    feats = ds.meta.features
    assert feats[OBS_STATE]["shape"] == [3] or tuple(feats[OBS_STATE]["shape"]) == (3,)
    assert tuple(feats[OBS_TARGETS]["shape"]) == (6, 5)
    assert tuple(feats[OBS_TARGET_MASK]["shape"]) == (6,)
    assert tuple(feats[OBS_EGO_MAP]["shape"]) == (4, 128, 128) and feats[OBS_EGO_MAP]["dtype"] == "uint8"
    item = ds[0]
    assert item[ACTION].shape == (2,) and item[ACTION].dtype == torch.float32
    assert item["task"] == "frontier exploration"
    assert {ds[9 * i]["task"] for i in range(3)} == {
        "frontier exploration",
        "uncertainty-based hybrid",
        "time-based hybrid",
    }
    dones = [bool(ds[i][NEXT_DONE]) for i in range(9)]
    assert dones == [False] * 8 + [True]
    assert not (config.root / STATE_DIR).exists()


def test_stored_ego_map_decodes_to_the_generated_float_map(built: Callable[..., BuildConfig]) -> None:
    config = built(episodes=2, max_steps=6)
    spec = make_plan(config)[1]
    expected = synthetic_episode(spec, 6).frames[OBS_EGO_MAP]
    ds = load(config.root)
    for t in range(6):
        stored = ds[6 + t][OBS_EGO_MAP]
        assert stored.dtype == torch.int64  # LeRobot's conversion of the uint8 column
        assert torch.equal(decode_ego_map(stored), torch.from_numpy(decode_ego_map_np(expected[t])))


def test_provenance_records_every_episode_and_the_build(built: Callable[..., BuildConfig]) -> None:
    config = built(episodes=4)
    meta = json.loads((config.root / BUILD_META).read_text())
    assert meta["complete"] is True
    assert meta["build_config"] == config.to_dict()
    assert meta["versions"]["lerobot"].startswith("0.6")
    assert "commit" in meta["git"]
    assert meta["episodes"] == 4 and meta["frames"] == 4 * config.max_steps
    rows = read_jsonl(config.root / EPISODES_META)
    plan = make_plan(config)
    assert [r["episode_index"] for r in rows] == [0, 1, 2, 3]
    for row, spec in zip(rows, plan, strict=True):
        assert (row["expert"], row["map_spec"], row["episode_seed"], row["map_seed"]) == (
            spec.expert,
            spec.map_spec,
            spec.episode_seed,
            spec.map_seed,
        )
        assert row["env_params"]
    rebuilt = BuildConfig.from_dict(meta["build_config"], root=config.root.parent / "rebuilt")
    build_dataset(rebuilt, progress=False)
    assert_same_frames(config.root, rebuilt.root)
    card = (config.root / "README.md").read_text()
    for needle in (
        "frontier",
        "uncertainty",
        "time",
        "procedural",
        '"episodes": 4',
        "lerobot-matt build-dataset",
    ):
        assert needle in card


def test_workers_do_not_change_the_episodes(built: Callable[..., BuildConfig]) -> None:
    one = built("one", episodes=5, workers=1)
    two = built("two", episodes=5, workers=2, checkpoint_every=3)
    assert_same_frames(one.root, two.root)


def test_refuses_to_build_into_an_existing_dataset(built: Callable[..., BuildConfig], make_config) -> None:
    config = built()
    before = sorted((p.relative_to(config.root), p.stat().st_mtime_ns) for p in config.root.rglob("*"))
    with pytest.raises(BuildStateError, match="already exists"):
        build_dataset(make_config(), progress=False)
    after = sorted((p.relative_to(config.root), p.stat().st_mtime_ns) for p in config.root.rglob("*"))
    assert before == after


def test_resume_of_a_complete_dataset_does_nothing(built: Callable[..., BuildConfig], make_config) -> None:
    config = built()
    summary = build_dataset(make_config(resume=True), progress=False)
    assert summary.new_episodes == 0 and summary.episodes == config.episodes
    with pytest.raises(BuildStateError, match="other settings"):
        build_dataset(make_config(resume=True, seed=99), progress=False)


def test_normalisation_stats_keep_mask_and_map_in_range(built: Callable[..., BuildConfig]) -> None:
    config = built(episodes=3)
    stats = load(config.root).meta.stats
    for key in (OBS_TARGET_MASK, OBS_EGO_MAP):
        assert np.all(np.asarray(stats[key]["min"]) == 0.0)
        assert np.all(np.asarray(stats[key]["max"]) == 1.0)
    ego_mean = np.asarray(stats[OBS_EGO_MAP]["mean"])
    assert ego_mean.shape == (4, 1, 1)  # per channel, in the decoded units
    assert 0.0 <= ego_mean.min() and ego_mean.max() <= 1.0 and ego_mean.max() > 0.0
    # untouched keys keep LeRobot's own statistics
    assert np.asarray(stats[ACTION]["max"]).max() <= 10.0


def test_summary_counts(built: Callable[..., BuildConfig], make_config) -> None:
    summary = build_dataset(make_config("s", episodes=6, max_steps=5), progress=False)
    assert summary.episodes == 6 and summary.frames == 30
    assert summary.per_expert_and_map == {(e, "procedural"): 2 for e in ("frontier", "uncertainty", "time")}
    assert summary.bytes_on_disk > 0
    assert "frames/s" in summary.format()
    assert episode_lengths(summary.root) == [5] * 6


def test_resume_after_a_kill_before_the_first_commit_starts_over(make_config) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_matt.dataset_builders.features import dataset_features

    config = make_config("early", episodes=2, max_steps=4)
    LeRobotDataset.create(  # what a build killed right after LeRobot's create() leaves behind
        config.repo_id, fps=10, features=dataset_features(6), root=config.root, use_videos=False
    )
    summary = build_dataset(make_config("early", episodes=2, max_steps=4, resume=True), progress=False)
    assert summary.episodes == 2 and load(config.root).meta.total_episodes == 2


def test_resume_into_a_foreign_folder_refuses(make_config, tmp_path) -> None:
    root = tmp_path / "foreign"
    root.mkdir()
    (root / "notes.txt").write_text("not a dataset")
    with pytest.raises(BuildStateError, match="no interrupted build"):
        build_dataset(make_config("foreign", resume=True), progress=False)
    assert (root / "notes.txt").read_text() == "not a dataset"


def test_resume_on_a_missing_folder_builds_from_scratch(make_config) -> None:
    summary = build_dataset(make_config("fresh", episodes=2, max_steps=3, resume=True), progress=False)
    assert summary.new_episodes == 2 and load(summary.root).meta.total_episodes == 2
