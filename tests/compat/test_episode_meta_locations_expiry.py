"""Expiry of ``lerobot_matt/compat/episode_meta_locations.py``: LeRobot's ``aggregate_datasets`` still
writes ``meta/episodes`` rows that name another file than the one they are in (here: one that does not
exist)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pyarrow.parquet as pq
from lerobot.datasets.aggregate import aggregate_datasets

from lerobot_matt.compat import pandas_array_fix
from lerobot_matt.compat.episode_meta_locations import CHUNK_COLUMN, FILE_COLUMN

from .conftest import REPO_ID


def _episode_files(root: Path) -> list[Path]:
    return sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))


def test_a_merge_of_multi_file_sources_still_names_missing_files(
    matt_dataset: Callable[..., Path], unpatched: Callable[[ModuleType], None], tmp_path: Path
) -> None:
    sources = [matt_dataset(name, episodes=2, length=8, sessions=2) for name in ("a", "b")]
    assert all(len(_episode_files(s)) == 2 for s in sources), "each source needs two episode-metadata files"
    unpatched(pandas_array_fix)
    pandas_array_fix.apply()  # a separate defect that would stop the aggregation first
    out = tmp_path / "merged"
    aggregate_datasets(repo_ids=[REPO_ID, REPO_ID], aggr_repo_id="t/merged", roots=sources, aggr_root=out)
    misplaced = []
    for path in _episode_files(out):
        table = pq.read_table(path, columns=[CHUNK_COLUMN, FILE_COLUMN])
        own = (int(path.parent.name.removeprefix("chunk-")), int(path.stem.removeprefix("file-")))
        rows = zip(table.column(CHUNK_COLUMN).to_pylist(), table.column(FILE_COLUMN).to_pylist(), strict=True)
        misplaced += [(str(path.relative_to(out)), row) for row in rows if row != own]
    assert misplaced, (
        "upstream fixed it: aggregate_datasets writes the meta/episodes location of every row: delete "
        "lerobot_matt/compat/episode_meta_locations.py"
    )
