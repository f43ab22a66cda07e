"""Our provenance files for a dataset made by LeRobot's dataset tools from datasets we built.

LeRobot's ``delete_episodes``, ``split`` and ``merge`` create a new dataset folder with LeRobot's own
``meta/`` files only: ``meta/matt_build.json`` (the build config and the env parameters, which
``matt_diff``'s safe sampling reads) and ``meta/matt_episodes.jsonl`` (what made each episode, which
``lerobot-matt diagnose`` and ``lerobot-matt view`` replay) are lost. :func:`carry_provenance` writes them
for the result: each result episode is matched to its source episode by content (length and a hash of
its state and action columns), so nothing here depends on how LeRobot renumbers episodes, and an
episode that matches nothing is an error.
"""

from __future__ import annotations

import collections
import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.dataset_builders.card import write_card
from lerobot_matt.dataset_builders.norm_stats import data_files
from lerobot_matt.dataset_builders.provenance import (
    BUILD_META,
    EPISODES_META,
    read_jsonl,
    write_json_atomic,
    write_jsonl_atomic,
)

_INDEX_COLUMNS = ("episode_index", "index")


def _column_values(column: pa.ChunkedArray) -> np.ndarray:
    flat = column.combine_chunks()
    while pa.types.is_list(flat.type) or pa.types.is_fixed_size_list(flat.type):
        flat = flat.flatten()
    return flat.to_numpy(zero_copy_only=False).astype(np.float32).reshape(len(column), -1)


def episode_fingerprints(root: Path) -> dict[int, tuple[str, int]]:
    """``{episode_index: (content hash, first global index)}`` from the state and action columns."""
    columns = [OBS_STATE, ACTION, *_INDEX_COLUMNS]
    table = pa.concat_tables([pq.read_table(p, columns=columns) for p in data_files(root)])
    episodes = table.column("episode_index").to_numpy()
    index = table.column("index").to_numpy()
    values = np.concatenate(
        [_column_values(table.column(OBS_STATE)), _column_values(table.column(ACTION))], 1
    )
    out: dict[int, tuple[str, int]] = {}
    for ep in np.unique(episodes):
        rows = np.flatnonzero(episodes == ep)
        rows = rows[np.argsort(index[rows])]
        digest = hashlib.sha256(np.ascontiguousarray(values[rows]).tobytes()).hexdigest()
        out[int(ep)] = (f"{len(rows)}:{digest}", int(index[rows[0]]))
    return out


def read_build_meta(root: Path) -> dict[str, Any]:
    path = root / BUILD_META
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} not found: {root} is not a dataset built by lerobot-matt build-dataset"
        )
    return json.loads(path.read_text())


def carry_provenance(
    sources: Sequence[Path], result: Path, repo_id: str, operation: str, command: str
) -> dict[str, Any]:
    """Write ``meta/matt_build.json``, ``meta/matt_episodes.jsonl`` and the card of ``result``.

    The build config (and its ``rebuild`` line) stay those of the first source's build; ``edits`` lists
    every edit since, with the command that made it."""
    pool: dict[str, collections.deque[dict[str, Any]]] = collections.defaultdict(collections.deque)
    metas = []
    for src in sources:
        metas.append(read_build_meta(src))
        rows = {int(r["episode_index"]): r for r in read_jsonl(src / EPISODES_META)}
        for ep, (key, _) in sorted(episode_fingerprints(src).items()):
            if ep not in rows:
                raise KeyError(f"{src / EPISODES_META} has no row for episode_index {ep}")
            pool[key].append({**rows[ep], "edit_origin": {"root": str(src), "episode_index": ep}})
    new_rows = []
    for ep, (key, start) in sorted(episode_fingerprints(result).items()):
        if not pool[key]:
            raise ValueError(f"{result}: episode {ep} matches no episode of {[str(s) for s in sources]}")
        row = pool[key].popleft()  # identical episodes are taken in source order
        new_rows.append({**row, "episode_index": ep, "index": start})
    counts = collections.Counter((r["expert"], r["map_spec"]) for r in new_rows)
    meta = dict(metas[0])
    meta.pop("totals", None)  # build totals describe the source build, not this subset
    meta["episodes"] = len(new_rows)
    meta["frames"] = int(sum(int(r["length"]) for r in new_rows))
    meta["episodes_per_expert_and_map"] = [
        {"expert": e, "map": m, "episodes": n} for (e, m), n in sorted(counts.items())
    ]
    step = {
        "operation": operation,
        "command": command,
        "sources": [
            {"root": str(s), "repo_id": m["build_config"]["repo_id"], "recipe": m["recipe"]}
            for s, m in zip(sources, metas, strict=True)
        ],
    }
    meta["edits"] = [*metas[0].get("edits", []), step]
    if any(m.get("env_params") != metas[0].get("env_params") for m in metas[1:]):
        # One dataset, one set of dynamics: safe sampling would use the first source's silently.
        raise ValueError(f"{operation}: the sources were built with different env_params ({BUILD_META})")
    write_jsonl_atomic(result / EPISODES_META, new_rows)
    write_json_atomic(result / BUILD_META, meta)
    write_card(result, repo_id, meta)
    return meta
