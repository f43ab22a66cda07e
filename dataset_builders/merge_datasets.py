"""Merge the shards of a ``--shard I/N`` build into one dataset with LeRobot's own aggregation.

The data files and LeRobot's metadata are written by ``lerobot.datasets.aggregate.aggregate_datasets``
(the engine behind ``lerobot-edit-dataset --operation.type merge``). Around it this module:

* checks before anything is written that the folders are the complete shards ``0/N .. N-1/N`` of one
  recipe, and orders them by shard index, so the merged episode order is the unsharded plan order;
* rewrites ``meta/stats.json`` from the merged per-episode statistics: ``aggregate_datasets`` pools the
  shards' ``stats.json``, whose ``index`` / ``episode_index`` / ``task_index`` statistics describe each
  shard's *own* numbering, while it does shift those columns in the per-episode statistics;
* writes our provenance for the merged set: ``meta/matt_build.json`` (the unsharded config and rebuild
  command, which shards, their episode ranges and counts, the codes that built them),
  ``meta/matt_episodes.jsonl`` (renumbered) and the dataset card.
"""

from __future__ import annotations

import logging
import shutil
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np
from lerobot.datasets.aggregate import aggregate_datasets
from lerobot.datasets.compute_stats import aggregate_stats
from lerobot.datasets.io_utils import load_nested_dataset, write_stats
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.datasets.utils import EPISODES_DIR
from lerobot.utils.utils import unflatten_dict

from lerobot_matt.compat import pandas_array_fix
from lerobot_matt.compat.episode_meta_locations import fix_episode_meta_locations
from lerobot_matt.dataset_builders.build_totals import build_totals
from lerobot_matt.dataset_builders.card import write_card
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.norm_stats import fix_stats
from lerobot_matt.dataset_builders.provenance import (
    BUILD_META,
    EPISODES_META,
    read_jsonl,
    rebuild_command,
    write_json_atomic,
    write_jsonl_atomic,
)
from lerobot_matt.dataset_builders.shard import Shard
from lerobot_matt.dataset_builders.store import VIDEO_BACKEND, read_build_meta

logger = logging.getLogger(__name__)

MERGE_TOOL = "lerobot.datasets.aggregate.aggregate_datasets"


class MergeError(ValueError):
    """The folders are not the complete shards of one build (the message names the culprit)."""


@dataclass(frozen=True)
class ShardInfo:
    root: Path
    shard: Shard
    meta: dict[str, Any]


@dataclass
class MergeSummary:
    root: Path
    repo_id: str
    shards: int
    episodes: int
    frames: int

    def format(self) -> str:
        return (
            f"merged {self.shards} shards into {self.repo_id} in {self.root}: "
            f"{self.episodes} episodes, {self.frames} frames (with {MERGE_TOOL})"
        )


def _read_shard(root: Path) -> ShardInfo:
    meta = read_build_meta(root)
    if meta is None:
        raise MergeError(f"{root} is not a lerobot-matt dataset (no {BUILD_META})")
    if not meta.get("complete"):
        raise MergeError(f"{root} is an unfinished build; finish it with --resume before merging")
    shard = meta["build_config"].get("shard")
    if shard is None:
        raise MergeError(f"{root} was not built with --shard; only the shards of one build can be merged")
    return ShardInfo(root, Shard.parse(shard), meta)


def check_shards(roots: Sequence[Path]) -> list[ShardInfo]:
    """The shards in shard order, after checking that they are exactly 0/N .. N-1/N of one recipe."""
    if not roots:
        raise MergeError("no shard folders given")
    infos = [_read_shard(Path(r)) for r in roots]
    counts = {info.shard.count for info in infos}
    if len(counts) != 1:
        raise MergeError(
            f"the shards come from builds split differently: {sorted(str(i.shard) for i in infos)}"
        )
    count = counts.pop()
    seen = Counter(info.shard.index for info in infos)
    twice = sorted(i for i, n in seen.items() if n > 1)
    missing = sorted(set(range(count)) - set(seen))
    if twice:
        raise MergeError(f"shard(s) {', '.join(f'{i}/{count}' for i in twice)} given more than once")
    if missing:
        raise MergeError(f"shard(s) {', '.join(f'{i}/{count}' for i in missing)} missing")
    infos.sort(key=lambda info: info.shard.index)
    reference = shard_contents(infos[0].meta)
    for info in infos[1:]:
        other = shard_contents(info.meta)
        if other != reference:
            diff = sorted(k for k in set(reference) | set(other) if reference.get(k) != other.get(k))
            raise MergeError(
                f"{info.root} (shard {info.shard}) was built with other settings than {infos[0].root}: "
                + ", ".join(diff)
            )
    return infos


def shard_contents(meta: dict[str, Any]) -> dict[str, Any]:
    """What a shard's episodes are made of: its recipe without the shard and without what only names
    where it lives (repo id, folder; ``BuildConfig.comparable_recipe``), map files by their content hash
    rather than their path, since each machine may keep the floor plans in another folder (each
    episode's provenance keeps the path its shard read)."""
    recipe = BuildConfig.comparable_recipe(meta["recipe"])
    recipe.pop("shard", None)
    hashes = {m["spec"]: m["sha256"] for m in meta.get("maps", []) if m.get("sha256")}
    specs = meta["build_config"]["maps"]
    recipe["maps"] = [
        f"sha256:{hashes[spec]}" if spec in hashes else entry
        for spec, entry in zip(specs, recipe["maps"], strict=True)
    ]
    return recipe


def _as_array(value: Any) -> np.ndarray:
    # Parquet hands nested lists back as object arrays of arrays; stack them into a numeric array.
    if isinstance(value, np.ndarray) and value.dtype == object:
        return np.stack([_as_array(v) for v in value])
    if isinstance(value, list):
        return np.stack([_as_array(v) for v in value]) if value else np.asarray(value)
    return np.asarray(value)


def episode_stats(root: Path) -> list[dict[str, dict[str, np.ndarray]]]:
    """The per-episode statistics LeRobot keeps in ``meta/episodes`` (``stats/<key>/<stat>`` columns)."""
    table = load_nested_dataset(root / EPISODES_DIR)
    columns = [c for c in table.column_names if c.startswith("stats/")]
    table = table.select_columns(columns).with_format("numpy")
    out = []
    for row in table:
        flat = {name.removeprefix("stats/"): _as_array(value) for name, value in row.items()}
        out.append(unflatten_dict(flat))
    return out


def recompute_dataset_stats(root: Path) -> None:
    """``meta/stats.json`` = LeRobot's ``aggregate_stats`` over the merged per-episode statistics."""
    write_stats(aggregate_stats(episode_stats(root)), root)
    fix_stats(root)  # the mask / ego-map value range, as in an unsharded build


def merged_metadata(
    infos: Sequence[ShardInfo], rows: list[dict[str, Any]], repo_id: str, out: Path
) -> dict[str, Any]:
    """``meta/matt_build.json`` of the merged set: the unsharded build it equals, and its shards."""
    first = infos[0].meta
    config = BuildConfig.from_dict(first["build_config"], repo_id=repo_id, root=out, shard=None, resume=False)
    codes = [{"versions": i.meta.get("versions"), "git": i.meta.get("git")} for i in infos]
    same_code = all(c == codes[0] for c in codes)
    counts = Counter((row["expert"], row["map_spec"]) for row in rows)
    return {
        **{k: v for k, v in first.items() if k not in ("build_config", "recipe", "rebuild")},
        # One code for all shards is the common case; otherwise the top level says so, per shard below.
        "versions": first.get("versions") if same_code else None,
        "git": first.get("git") if same_code else {"commit": None, "dirty": None, "mixed": True},
        "build_config": config.to_dict(),
        "recipe": config.recipe(),
        "rebuild": rebuild_command(config),
        "complete": True,
        "episodes": len(rows),
        "frames": int(sum(row["length"] for row in rows)),
        "episodes_per_expert_and_map": [
            {"expert": e, "map": m, "episodes": n} for (e, m), n in sorted(counts.items())
        ],
        "totals": build_totals(rows),
        "merged": {
            "tool": MERGE_TOOL,
            "lerobot": version("lerobot"),
            "shards": [
                {
                    "shard": str(i.shard),
                    "repo_id": i.meta["build_config"]["repo_id"],
                    "root": str(i.root),
                    "episodes": i.meta["episodes"],
                    "frames": i.meta["frames"],
                    "plan_indices": [
                        i.shard.episode_range(config.episodes).start,
                        i.shard.episode_range(config.episodes).stop - 1,
                    ],
                    "versions": i.meta.get("versions"),
                    "git": i.meta.get("git"),
                }
                for i in infos
            ],
        },
    }


def merge_shards(roots: Sequence[Path], repo_id: str, out: Path) -> MergeSummary:
    """Merge the complete shard folders ``roots`` (any order) into a new dataset ``out``."""
    out = Path(out)
    infos = check_shards(roots)
    if out.exists() and any(out.iterdir()):
        raise MergeError(f"--root {out} already exists and is not empty: refusing to overwrite it")
    if out.exists():
        out.rmdir()  # LeRobot's create() makes the folder itself
    rows: list[dict[str, Any]] = []
    for info in infos:
        for row in read_jsonl(info.root / EPISODES_META):
            rows.append({**row, "episode_index": len(rows)})
    expected = list(range(infos[0].meta["build_config"]["episodes"]))
    if [row["index"] for row in rows] != expected:
        raise MergeError("the shards' episodes do not cover the plan 0 .. E-1 once each in order")
    try:
        # LeRobot's aggregation round-trips the data through pandas, which our Array2D/3D columns
        # need fixed for (compat.pandas_array_fix, shared with `lerobot-matt edit-dataset`).
        pandas_array_fix.apply()
        aggregate_datasets(
            repo_ids=[i.meta["build_config"]["repo_id"] for i in infos],
            aggr_repo_id=repo_id,
            roots=[i.root for i in infos],
            aggr_root=out,
        )
        fix_episode_meta_locations(out)
        recompute_dataset_stats(out)
        meta = merged_metadata(infos, rows, repo_id, out)
        write_jsonl_atomic(out / EPISODES_META, rows)
        write_json_atomic(out / BUILD_META, meta)
        write_card(out, repo_id, meta)
        dataset = LeRobotDataset(repo_id, root=out, video_backend=VIDEO_BACKEND)
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)  # never leave a half-merged folder behind
        raise
    if dataset.meta.total_episodes != len(rows):
        raise MergeError(f"merged {dataset.meta.total_episodes} episodes, the shards hold {len(rows)}")
    return MergeSummary(out, repo_id, len(infos), len(rows), int(dataset.meta.total_frames))
