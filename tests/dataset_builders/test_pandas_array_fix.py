"""The pandas operations LeRobot's dataset tools run on our Array2D/Array3D columns."""

from pathlib import Path

import datasets
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from lerobot_matt.compat import pandas_array_fix


def _frame(tmp_path: Path, n: int, name: str) -> pd.DataFrame:
    features = datasets.Features(
        {
            "ego": datasets.Array3D(dtype="uint8", shape=(2, 3, 3)),
            "targets": datasets.Array2D(dtype="float32", shape=(2, 5)),
            "episode_index": datasets.Value("int64"),
        }
    )
    rng = np.random.default_rng(n)
    ds = datasets.Dataset.from_dict(
        {
            "ego": rng.integers(0, 256, (n, 2, 3, 3)).astype(np.uint8),
            "targets": rng.normal(size=(n, 2, 5)).astype(np.float32),
            "episode_index": np.arange(n) // 2,
        },
        features=features,
    )
    path = tmp_path / f"{name}.parquet"
    ds.to_parquet(path)
    return pd.read_parquet(path)


def test_row_selection_concat_and_arrow_round_trip(tmp_path: Path) -> None:
    pandas_array_fix.apply()
    a, b = _frame(tmp_path, 6, "a"), _frame(tmp_path, 4, "b")
    kept = a[a["episode_index"] != 1]
    assert len(kept) == 4
    np.testing.assert_array_equal(np.stack(list(kept["ego"])), np.stack(list(a["ego"]))[[0, 1, 4, 5]])
    both = pd.concat([a, b], ignore_index=True)
    assert len(both) == 10 and np.asarray(both["targets"].array).shape == (10, 2, 5)
    table = pa.Table.from_pandas(both, preserve_index=False)
    pq.write_table(table, tmp_path / "both.parquet")
    back = pd.read_parquet(tmp_path / "both.parquet")
    assert table.schema.field("ego").type == pq.read_schema(tmp_path / "a.parquet").field("ego").type
    np.testing.assert_array_equal(np.asarray(back["ego"].array), np.asarray(both["ego"].array))
    assert back["ego"].dtype.value_type == np.uint8
