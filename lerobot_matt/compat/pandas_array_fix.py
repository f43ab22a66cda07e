"""Row selection, concatenation and Arrow conversion of pandas columns that hold ``datasets`` ArrayXD data.

What it changes: ``datasets.features.features.PandasArrayExtensionDtype._metadata`` and
``PandasArrayExtensionArray.take`` / ``._concat_same_type`` / ``.__arrow_array__``, in the current process
only; nothing is written to disk. Written against datasets 4.8.5 with pandas 2.3.3 and pyarrow 26.0.1
(lerobot 0.6.1). Not installed at import: :func:`apply` is called by ``lerobot-matt edit-dataset``
(``dataset_builders/edit_dataset.py``) and ``lerobot-matt merge-datasets``
(``dataset_builders/merge_datasets.py``) just before they run LeRobot's dataset tools.

Why: LeRobot's dataset tools (``lerobot-edit-dataset``: delete_episodes, split, merge, recompute_stats;
``aggregate_datasets``) read each data file with ``pd.read_parquet`` and select rows with ``df[mask]``.
Once ``datasets`` is imported, our ``observation.targets`` (Array2D float32) and ``observation.ego_map``
(Array3D uint8) columns become ``PandasArrayExtensionArray`` columns, and ``datasets`` has four bugs there:

* ``PandasArrayExtensionDtype._metadata`` is the string ``"value_type"`` instead of a tuple, so every dtype
  comparison pandas makes while taking rows raises ``AttributeError: ... no attribute 'v'``
  (huggingface/datasets#8375; fix PRs #8376, #8377, #8464, none released);
* ``PandasArrayExtensionArray.take(allow_fill=True)`` converts pandas' NaN fill value to the column's
  dtype even when nothing is filled, which fails for integer columns with
  ``ValueError: cannot convert float NaN to integer`` (huggingface/datasets#8465, fix PRs #8418 / #8486
  not released; seen from LeRobot as huggingface/lerobot#2302);
* ``pd.concat`` (merge): ``_concat_same_type`` stacks the pieces only when their *whole* shapes agree, so
  two data files of different lengths become a 2-row object array (``ValueError: Shape of passed values
  is (2, 12), indices imply (80, 12)``): no upstream issue found; filed-as: none;
* ``pa.Table.from_pandas`` cannot convert the column (``ArrowTypeError: Did not pass numpy.dtype
  object``): the array has no ``__arrow_array__``: no upstream issue found; filed-as: none.

How: ``take`` keeps the original semantics (rows copied unchanged, ``-1`` indices filled only where pandas
asks for a fill), and the Arrow conversion gives back the ``datasets`` extension type the column was read
from, so a data file round-trips with the same schema.

Delete each repair when the pinned ``datasets`` release has its fix, the module when all four are in:
``tests/compat/test_pandas_array_fix_expiry.py`` runs ``datasets``' own methods on the four cases and fails,
naming the one, once it works.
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


# What apply() replaces, saved so that remove() (the expiry tests) can put datasets' own code back.
_ORIGINALS: dict[str, Any] = {
    "metadata": PandasArrayExtensionDtype._metadata,
    **{name: vars(PandasArrayExtensionArray)[name] for name in ("take", "_concat_same_type")},
}


def apply() -> None:
    """Install the four repairs (idempotent)."""
    if is_installed():
        return
    PandasArrayExtensionDtype._metadata = ("value_type",)  # type: ignore[assignment]
    PandasArrayExtensionArray.take = _take  # type: ignore[method-assign, assignment]
    PandasArrayExtensionArray._concat_same_type = classmethod(_concat_same_type)  # type: ignore[assignment]
    PandasArrayExtensionArray.__arrow_array__ = _arrow_array  # type: ignore[attr-defined]
    setattr(PandasArrayExtensionArray, _FLAG, True)


def remove() -> None:
    """Put ``datasets``' own dtype metadata and methods back (idempotent)."""
    if not is_installed():
        return
    PandasArrayExtensionDtype._metadata = _ORIGINALS["metadata"]
    PandasArrayExtensionArray.take = _ORIGINALS["take"]  # type: ignore[method-assign]
    PandasArrayExtensionArray._concat_same_type = _ORIGINALS["_concat_same_type"]  # type: ignore[method-assign]
    del PandasArrayExtensionArray.__arrow_array__  # type: ignore[attr-defined]
    delattr(PandasArrayExtensionArray, _FLAG)


def is_installed() -> bool:
    return bool(getattr(PandasArrayExtensionArray, _FLAG, False))
