"""Repair of ``meta/episodes`` location columns after LeRobot's dataset aggregation.

What it changes: no code; it rewrites the files LeRobot's ``aggregate_datasets`` wrote (the
``meta/episodes/chunk_index`` / ``file_index`` columns of ``meta/episodes/*/*.parquet``). Written against
lerobot 0.6.1. Called by ``lerobot-matt merge-datasets`` and ``lerobot-matt edit-dataset`` after LeRobot's
tool ran.

Why: LeRobot 0.6.1's ``aggregate_datasets`` (behind ``lerobot-edit-dataset`` merge) keeps each source
episode's ``meta/episodes/chunk_index`` / ``file_index`` (offset by the destination's current file) while
appending the rows into the destination's own, fewer, files. A source with several episode-metadata
files (any build of more than a few dozen episodes) therefore yields rows that point at files which do
not exist. ``LeRobotDataset`` never reads those columns and loads the result, but a second merge or
edit of it fails with ``FileNotFoundError: .../meta/episodes/chunk-000/file-001.parquet``.
:func:`fix_episode_meta_locations` sets both columns to the file each row actually lives in.

Waits for: no upstream issue found for these two columns; filed-as: none (huggingface/lerobot#2550 and
#2861, both merged before 0.6.1, fixed related index bugs of the same function).
Delete this module when LeRobot's aggregation writes the right locations:
``tests/compat/test_episode_meta_locations_expiry.py`` merges two multi-file sources unrepaired and fails
then.
"""

from __future__ import annotations

import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

CHUNK_COLUMN = "meta/episodes/chunk_index"
FILE_COLUMN = "meta/episodes/file_index"


def _index(name: str, prefix: str) -> int:
    if not name.startswith(prefix) or not name[len(prefix) :].isdigit():
        raise ValueError(f"unexpected episode-metadata path part {name!r} (expected {prefix}NNN)")
    return int(name[len(prefix) :])


def fix_episode_meta_locations(root: Path) -> int:
    """Rewrite, in place, every ``meta/episodes`` file whose rows name another file; returns the number
    of rows corrected."""
    fixed = 0
    for path in sorted((Path(root) / "meta" / "episodes").glob("chunk-*/file-*.parquet")):
        chunk, file = _index(path.parent.name, "chunk-"), _index(path.stem, "file-")
        table = pq.read_table(path)
        for column in (CHUNK_COLUMN, FILE_COLUMN):
            if column not in table.column_names:
                raise KeyError(f"{path} has no column {column!r}")
        wrong = sum(v != chunk for v in table.column(CHUNK_COLUMN).to_pylist()) + sum(
            v != file for v in table.column(FILE_COLUMN).to_pylist()
        )
        if not wrong:
            continue
        for column, value in ((CHUNK_COLUMN, chunk), (FILE_COLUMN, file)):
            i = table.column_names.index(column)
            kind = table.schema.field(column).type
            table = table.set_column(i, column, pa.array([value] * table.num_rows, type=kind))
        tmp = path.with_suffix(".parquet.tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, path)  # atomic: a crash leaves the old file or the new one, never half of one
        fixed += table.num_rows
    return fixed
