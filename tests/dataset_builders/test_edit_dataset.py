"""LeRobot's lerobot-edit-dataset operations on one of our datasets (through ``lerobot-matt edit-dataset``):
delete_episodes -> split -> merge -> recompute_stats, each result loaded by LeRobot, read bit-identically by
the loader patch, with our statistics and provenance that safe sampling can read; lerobot-train for 2 steps
on the last one, which went through all four operations."""

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch

from lerobot_matt.compat import loader_patch
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.edit_dataset import edit_dataset
from lerobot_matt.dataset_builders.features import OBS_EGO_MAP, OBS_TARGET_MASK
from lerobot_matt.dataset_builders.norm_stats import dataset_ego_map_stats
from lerobot_matt.dataset_builders.provenance import BUILD_META, EPISODES_META, read_jsonl
from lerobot_matt.dataset_builders.sampling import training_delta_timestamps
from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig

from .conftest import REPO_ID, load

BIN = Path(sys.executable).parent


def _samples(root: Path) -> list[dict]:
    ds = load(root, delta_timestamps=training_delta_timestamps())
    return [ds[i] for i in (0, len(ds) // 2, len(ds) - 1)]


def _check(root: Path, episodes: int, source_rows: list[dict]) -> None:
    ds = load(root)
    assert ds.meta.total_episodes == episodes
    was_installed = loader_patch.is_installed()
    try:
        loader_patch.remove()
        expected = _samples(root)
    finally:
        if was_installed:
            loader_patch.apply()
    for a, b in zip(expected, _samples(root), strict=True):
        assert list(a) == list(b)
        for key, value in a.items():
            if isinstance(value, torch.Tensor):
                assert value.dtype == b[key].dtype and torch.equal(value, b[key]), key
    stats = json.loads((root / "meta" / "stats.json").read_text())
    exact = dataset_ego_map_stats(root)
    for name in ("mean", "std", "q50"):
        np.testing.assert_allclose(np.asarray(stats[OBS_EGO_MAP][name]), exact[name], atol=1e-12)
    assert np.asarray(stats[OBS_EGO_MAP]["mean"]).shape == (4, 1, 1)
    for key in (OBS_EGO_MAP, OBS_TARGET_MASK):
        assert np.all(np.asarray(stats[key]["min"]) == 0) and np.all(np.asarray(stats[key]["max"]) == 1), key
    rows = read_jsonl(root / EPISODES_META)
    assert [r["episode_index"] for r in rows] == list(range(episodes))
    assert [r["length"] for r in rows] == [int(ds.meta.episodes[i]["length"]) for i in range(episodes)]
    by_seed = {r["episode_seed"]: r for r in source_rows}
    for r in rows:  # each episode keeps the provenance of the source episode it came from
        assert {
            k: v for k, v in by_seed[r["episode_seed"]].items() if k not in ("episode_index", "index")
        } == {k: v for k, v in r.items() if k not in ("episode_index", "index", "edit_origin")}
    build_meta = json.loads((root / BUILD_META).read_text())
    assert build_meta["episodes"] == episodes
    # What the policy reads from the carried provenance when it is built for training.
    MattDiffConfig().set_safety_dynamics_from_provenance(build_meta["env_params"])


def _train_two_steps(root: Path, repo_id: str, out: Path) -> None:
    """lerobot-train --policy.type=matt_diff for 2 steps; safe sampling reads its dynamics from the
    carried meta/matt_build.json, so this also checks the provenance of the edited dataset."""
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
    cmd = [str(BIN / "lerobot-train"), "--policy.type=matt_diff", "--policy.device=cpu"]
    cmd += ["--policy.push_to_hub=false", f"--dataset.repo_id={repo_id}", f"--dataset.root={root}"]
    cmd += ["--steps=2", "--batch_size=2", "--num_workers=0", "--log_freq=1", "--wandb.enable=false"]
    cmd += ["--policy.map_stem_channels=[8,8,8]", "--policy.map_embed_dim=16", "--policy.map_n_heads=2"]
    cmd += ["--policy.map_n_layers=1", "--policy.target_embed_dim=16", "--policy.down_dims=[16,32]"]
    cmd += [f"--output_dir={out}"]
    proc = subprocess.run(cmd, cwd=out.parent, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert (out / "checkpoints/last/pretrained_model/model.safetensors").is_file()


@pytest.mark.slow
def test_delete_split_merge_recompute_then_train(built: Callable[..., BuildConfig], tmp_path: Path) -> None:
    src = built(episodes=4, max_steps=12, source="env", experts=("frontier",)).root
    source_rows = read_jsonl(src / EPISODES_META)
    common = ["--repo_id", REPO_ID, "--root", str(src)]

    deleted = tmp_path / "deleted"
    edit_dataset(
        [
            *common,
            "--new_repo_id",
            "t/del",
            "--new_root",
            str(deleted),
            "--operation.type",
            "delete_episodes",
            "--operation.episode_indices",
            "[1]",
        ]
    )
    _check(deleted, 3, source_rows)
    assert [r["episode_seed"] for r in read_jsonl(deleted / EPISODES_META)] == [
        source_rows[i]["episode_seed"] for i in (0, 2, 3)
    ]

    splits = tmp_path / "splits"
    written = edit_dataset(
        [
            "--repo_id",
            "t/del",
            "--root",
            str(deleted),
            "--new_root",
            str(splits),
            "--operation.type",
            "split",
            "--operation.splits",
            '{"train": [0, 1], "val": [2]}',
        ]
    )
    assert sorted(r.root.name for r in written) == ["train", "val"]
    _check(splits / "train", 2, source_rows)
    _check(splits / "val", 1, source_rows)

    merged = tmp_path / "merged"
    edit_dataset(
        [
            "--new_repo_id",
            "t/merged",
            "--new_root",
            str(merged),
            "--operation.type",
            "merge",
            "--operation.repo_ids",
            "['t/train', 't/val']",
            "--operation.roots",
            f"['{splits / 'train'}', '{splits / 'val'}']",
        ]
    )
    _check(merged, 3, source_rows)
    assert [s["root"] for s in json.loads((merged / BUILD_META).read_text())["edits"][-1]["sources"]] == [
        str(splits / "train"),
        str(splits / "val"),
    ]

    recomputed = tmp_path / "recomputed"
    edit_dataset(
        [
            "--repo_id",
            "t/merged",
            "--root",
            str(merged),
            "--new_repo_id",
            "t/rs",
            "--new_root",
            str(recomputed),
            "--operation.type",
            "recompute_stats",
        ]
    )
    _check(recomputed, 3, source_rows)

    # The last dataset went through all four operations.
    _train_two_steps(recomputed, "t/rs", tmp_path / "train_rs")
