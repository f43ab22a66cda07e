"""meta/episodes location columns: every row names the file it lives in after the repair."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from lerobot_matt.compat.episode_meta_locations import (
    CHUNK_COLUMN,
    FILE_COLUMN,
    fix_episode_meta_locations,
)
from lerobot_matt.dataset_builders.config import BuildConfig

from .conftest import load


def _episode_files(root: Path) -> list[Path]:
    return sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))


def _point_elsewhere(path: Path, offset: int) -> None:
    """What LeRobot 0.6.1's aggregation leaves: rows naming files that are not theirs."""
    table = pq.read_table(path)
    i = table.column_names.index(FILE_COLUMN)
    kind = table.schema.field(FILE_COLUMN).type
    wrong = pa.array([offset + j for j in range(table.num_rows)], type=kind)
    pq.write_table(table.set_column(i, FILE_COLUMN, wrong), path)


def test_rows_point_at_their_own_file_after_the_fix(built: Callable[..., BuildConfig]) -> None:
    config = built("ds", episodes=4)  # one commit per 2 episodes: several episode-metadata files
    paths = _episode_files(config.root)
    assert len(paths) > 1
    before = {p: pq.read_table(p) for p in paths}
    for p in paths:
        _point_elsewhere(p, offset=5)
    assert fix_episode_meta_locations(config.root) == 4
    for p in paths:
        after = pq.read_table(p)
        assert set(after.column(FILE_COLUMN).to_pylist()) == {int(p.stem.split("-")[1])}
        assert set(after.column(CHUNK_COLUMN).to_pylist()) == {int(p.parent.name.split("-")[1])}
        # Nothing else changes (the builder wrote correct locations to begin with).
        for name in before[p].column_names:
            assert after.column(name).equals(before[p].column(name)), name
    assert fix_episode_meta_locations(config.root) == 0  # idempotent
    assert load(config.root).meta.total_episodes == 4


def test_missing_column_is_named(built: Callable[..., BuildConfig]) -> None:
    config = built("ds", episodes=2)
    path = _episode_files(config.root)[0]
    pq.write_table(pq.read_table(path).drop_columns([CHUNK_COLUMN]), path)
    with pytest.raises(KeyError, match=CHUNK_COLUMN):
        fix_episode_meta_locations(config.root)
