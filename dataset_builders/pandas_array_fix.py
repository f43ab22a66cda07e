"""Row selection on pandas frames that hold ``datasets`` Array2D/Array3D columns (process-local fix).

LeRobot's dataset tools (``lerobot-edit-dataset``: delete_episodes, split, merge, recompute_stats) read
each data file with ``pd.read_parquet`` and select rows with ``df[mask]``. Once ``datasets`` is imported,
our ``observation.targets`` (Array2D float32) and ``observation.ego_map`` (Array3D uint8) columns become
``PandasArrayExtensionArray`` columns, and ``datasets`` 4.8.5 has two bugs there:

* ``PandasArrayExtensionDtype._metadata`` is the string ``"value_type"`` instead of a tuple, so every dtype
  comparison pandas makes while taking rows raises ``AttributeError: ... no attribute 'v'``
  (huggingface/datasets#8375, fix PRs #8376 / #8464 not released);
* ``PandasArrayExtensionArray.take(allow_fill=True)`` converts pandas' NaN fill value to the column's
  dtype even when nothing is filled, which fails for integer columns with
  ``ValueError: cannot convert float NaN to integer`` (huggingface/lerobot#2302, noted in the review of
  datasets#8376).

``merge`` also concatenates such frames (``pd.concat``): ``PandasArrayExtensionArray._concat_same_type``
stacks the pieces only when their *whole* shapes agree, so two data files of different lengths become a
2-row object array (``ValueError: Shape of passed values is (2, 12), indices imply (80, 12)``). And it
writes the frame back with ``pa.Table.from_pandas``, which cannot convert the column
(``ArrowTypeError: Did not pass numpy.dtype object``): the array has no ``__arrow_array__``.

:func:`apply` repairs all three in the current process; nothing is written to disk. ``take`` keeps the
original semantics (rows copied unchanged, ``-1`` indices filled only where pandas asks for a fill), and
the Arrow conversion gives back the ``datasets`` extension type the column was read from, so a data file
round-trips with the same schema.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pyarrow as pa
from datasets.features.features import (
    Array2DExtensionType,
    Array3DExtensionType,
    Array4DExtensionType,
    Array5DExtensionType,
    PandasArrayExtensionArray,
    PandasArrayExtensionDtype,
)

_FLAG = "_lerobot_matt_fixed"
_EXTENSION_TYPES: dict[int, type[pa.ExtensionType]] = {
    2: Array2DExtensionType,
    3: Array3DExtensionType,
    4: Array4DExtensionType,
    5: Array5DExtensionType,
}


def _take(
    self: PandasArrayExtensionArray,
    indices: Sequence[int],
    allow_fill: bool = False,
    fill_value: Any = None,
) -> PandasArrayExtensionArray:
    idx = np.asarray(indices, dtype=np.int64)
    if not allow_fill:
        return PandasArrayExtensionArray(self._data.take(idx, axis=0), copy=False)
    if (idx < -1).any():
        raise ValueError("Invalid value in `indices`, must be all >= -1 for `allow_fill` is True")
    missing = idx == -1
    if len(self) == 0 and not missing.all():
        raise IndexError("Invalid take for empty PandasArrayExtensionArray, must be all -1.")
    if not missing.any():
        # The only change from datasets: no conversion of an unused (NaN) fill value.
        return PandasArrayExtensionArray(self._data.take(idx, axis=0), copy=False)
    # A real fill (pandas reindexing): datasets' own behaviour, which cannot put NaN into integer rows.
    value = self.dtype.na_value if fill_value is None else np.asarray(fill_value, dtype=self.dtype.value_type)
    took = self._data.take(idx, axis=0)
    took[missing] = [value] * int(missing.sum())
    return PandasArrayExtensionArray(took, copy=False)


def _concat_same_type(
    cls: type[PandasArrayExtensionArray], to_concat: Sequence[PandasArrayExtensionArray]
) -> PandasArrayExtensionArray:
    first = to_concat[0]._data
    if first.dtype != object and all(
        a._data.dtype == first.dtype and a._data.shape[1:] == first.shape[1:] for a in to_concat
    ):
        # Same per-row shape and dtype: rows are appended (datasets required equal row counts too).
        return cls(np.concatenate([a._data for a in to_concat], axis=0), copy=False)
    data = np.empty(sum(len(a._data) for a in to_concat), dtype=object)
    data[:] = [row for a in to_concat for row in a._data]
    return cls(data, copy=False)


def _nested_lists(flat: pa.Array, shape: tuple[int, ...]) -> pa.Array:
    """Variable-size list nesting, innermost axis first (the storage of datasets' ArrayXD types)."""
    out = flat
    n_items = len(flat)
    for size in reversed(shape):
        n_items //= size
        out = pa.ListArray.from_arrays(pa.array(np.arange(n_items + 1, dtype=np.int32) * size), out)
    return out


def _arrow_array(self: PandasArrayExtensionArray, type: pa.DataType | None = None) -> pa.Array:
    # pyarrow calls __arrow_array__(type=...): the argument name is fixed.
    data = self._data
    shape = tuple(data.shape[1:])
    if data.dtype == object or len(shape) not in _EXTENSION_TYPES:
        raise TypeError(f"cannot convert a ragged or {len(shape)}-D array column to Arrow")
    ext = _EXTENSION_TYPES[len(shape)](shape, str(data.dtype))
    if type is not None and type != ext:
        raise TypeError(f"column of type {ext} requested as {type}")
    storage = _nested_lists(pa.array(np.ascontiguousarray(data).reshape(-1)), shape)
    return pa.ExtensionArray.from_storage(ext, storage.cast(ext.storage_type))


def apply() -> None:
    """Install both fixes (idempotent)."""
    if getattr(PandasArrayExtensionArray, _FLAG, False):
        return
    PandasArrayExtensionDtype._metadata = ("value_type",)  # type: ignore[assignment]
    PandasArrayExtensionArray.take = _take  # type: ignore[method-assign, assignment]
    PandasArrayExtensionArray._concat_same_type = classmethod(_concat_same_type)  # type: ignore[assignment]
    PandasArrayExtensionArray.__arrow_array__ = _arrow_array  # type: ignore[attr-defined]
    setattr(PandasArrayExtensionArray, _FLAG, True)


def is_active() -> bool:
    return bool(getattr(PandasArrayExtensionArray, _FLAG, False))
