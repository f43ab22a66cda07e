"""Expiry of ``lerobot_matt/compat/pandas_array_fix.py``: ``datasets``' own pandas ArrayXD dtype and array
still fail on each of the four operations LeRobot's dataset tools run on our columns."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import datasets
import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
from datasets.features.features import PandasArrayExtensionArray

from lerobot_matt.compat import pandas_array_fix

FILE = "lerobot_matt/compat/pandas_array_fix.py"


def _frame(tmp_path: Path, n: int, name: str) -> pd.DataFrame:
    """A data file like ours (uint8 Array3D, float32 Array2D, int64 episode index) read with pandas."""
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


def _still_fails(action: Callable[[], object], error: type[Exception], pattern: str, fixed: str) -> None:
    try:
        action()
    except error as exc:
        assert re.search(pattern, str(exc)), f"{fixed}: a different error now: {exc!r}"
        return
    pytest.fail(f"upstream fixed {fixed}: delete that repair from {FILE} (the file once all four are fixed)")


@pytest.fixture
def frames(tmp_path: Path, unpatched: Callable[[ModuleType], None]) -> tuple[pd.DataFrame, pd.DataFrame]:
    unpatched(pandas_array_fix)
    a, b = _frame(tmp_path, 6, "a"), _frame(tmp_path, 4, "b")
    assert isinstance(a["ego"].array, PandasArrayExtensionArray)
    return a, b


def test_row_selection_still_fails_on_the_dtype_metadata(frames: tuple[pd.DataFrame, pd.DataFrame]) -> None:
    a, _ = frames
    _still_fails(
        lambda: a[a["episode_index"] != 1],
        AttributeError,
        r"has no attribute 'v'",
        "PandasArrayExtensionDtype._metadata (huggingface/datasets#8375)",
    )


def test_take_still_converts_an_unused_nan_fill_to_the_integer_dtype(
    frames: tuple[pd.DataFrame, pd.DataFrame],
) -> None:
    a, _ = frames
    _still_fails(
        lambda: a["ego"].array.take(np.array([0, 2]), allow_fill=True, fill_value=np.nan),
        ValueError,
        r"cannot convert float NaN to integer",
        "PandasArrayExtensionArray.take with an unused fill value (huggingface/datasets#8465)",
    )


def test_concatenating_files_of_different_lengths_still_loses_the_rows(
    frames: tuple[pd.DataFrame, pd.DataFrame],
) -> None:
    a, b = frames
    both = PandasArrayExtensionArray._concat_same_type([a["targets"].array, b["targets"].array])
    if len(both) == len(a) + len(b):
        pytest.fail(
            "upstream fixed PandasArrayExtensionArray._concat_same_type for pieces of different lengths: "
            f"delete that repair from {FILE} (the file once all four are fixed)"
        )
    assert len(both) == 2  # one object row per piece


def test_arrow_still_cannot_convert_the_column(frames: tuple[pd.DataFrame, pd.DataFrame]) -> None:
    a, _ = frames
    _still_fails(
        lambda: pa.Table.from_pandas(a, preserve_index=False),
        pa.ArrowTypeError,
        r"Did not pass numpy.dtype object",
        "the Arrow conversion of PandasArrayExtensionArray (__arrow_array__)",
    )
