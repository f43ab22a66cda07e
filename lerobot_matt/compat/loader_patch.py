"""Fast delta-timestamp queries on this project's datasets, bit-identical to LeRobot's own results.

What it changes: ``DatasetReader._query_hf_dataset``, ``DatasetReader.get_item`` and
``DatasetReader.__reduce_ex__`` (``lerobot.datasets.dataset_reader``), for readers of this project's
datasets only. Written against lerobot 0.6.1 with datasets 4.8.5 and torch 2.11.

Why: LeRobot 0.6.1 answers every delta-timestamp key with ``hf_dataset[key][rows]``. Because the dataset
carries a custom transform (``hf_transform_to_torch``), ``datasets`` >= 4.4 decodes the *whole row* (all
columns, the ego map included) through Python lists for every key, and ``get_item`` decodes the base row
in full before the delta query overwrites those keys. A training sample with 6 observation steps on 4
observation keys and 16 action steps therefore decodes the 64 KiB ego map about 40 times. A pure speed-up:
values, dtypes and key order are LeRobot's.

How: the delta query reads only the requested column from the underlying Arrow table and converts it
with numpy. The dtypes are the ones ``hf_transform_to_torch`` produces (``torch.tensor`` of Python
scalars): floating columns become ``torch.get_default_dtype()``, integer columns int64, boolean columns
bool. Anything the fast path does not understand (nulls, strings, an index mapping left by
``Dataset.select``) goes to LeRobot's original method. ``get_item`` runs LeRobot's own code on a view whose
base row skips the delta keys. Pickling a project reader goes through :func:`_rebuild_reader`, so a
spawned DataLoader worker (which never imports the plugin) installs the patch before it reads a sample.

Waits for: huggingface/lerobot#2895 (the ~40x ``_query_hf_dataset`` regression; also #2315, #2549,
#4392), fixed on LeRobot's main branch by huggingface/lerobot#4314 (per-key ``select_columns`` views),
merged after 0.6.1; the base-row decode in ``get_item``: no upstream issue found; filed-as: none.
Delete this module when the pinned LeRobot contains #4314 and ``get_item`` no longer decodes the delta
keys of the base row: ``tests/compat/test_loader_patch_expiry.py`` fails then, one test per half.

Scope: the fast path only runs for this project's datasets, recognised by the ego-map feature
``observation.ego_map`` in the dataset's ``meta/info.json`` (every lerobot-matt build has it, and it
is kept by merges, edits and Hub uploads, unlike files outside LeRobot's layout). For any other dataset
the patched methods (the delta query, ``get_item`` and pickling) call LeRobot's saved originals straight
away, so other policies' training is unchanged.

Opt-out: :func:`install_from_env` (called by ``lerobot_matt.compat.install()`` when ``lerobot_matt`` is
imported; ``lerobot-train`` imports the plugin before it builds the dataset) reads the environment
variable ``LEROBOT_MATT_LOADER_PATCH``: unset, empty, ``1``, ``on``, ``true`` or ``yes`` (the default: on)
install the patch; ``0``, ``off``, ``false`` or ``no`` (any case) leave LeRobot's ``DatasetReader``
untouched; any other value raises ``ValueError``. :func:`is_installed` tells whether it is installed;
:func:`apply` and :func:`remove` switch it explicitly, whatever the variable says.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pyarrow as pa
import torch
from lerobot.datasets.dataset_reader import DatasetReader

from lerobot_matt.dataset_builders.features import OBS_EGO_MAP

logger = logging.getLogger(__name__)

_ORIGINAL_QUERY: Callable[[DatasetReader, dict[str, list[int]]], dict] = DatasetReader._query_hf_dataset
_ORIGINAL_GET_ITEM: Callable[[DatasetReader, Any], dict] = DatasetReader.get_item
# Inherited from object (DatasetReader defines none): what pickles a reader that is not ours.
_ORIGINAL_REDUCE_EX: Callable[[DatasetReader, int], Any] = DatasetReader.__reduce_ex__
_PATCH_FLAG = "_lerobot_matt_fast_query"

ENV_VAR = "LEROBOT_MATT_LOADER_PATCH"
_ENV_ON = frozenset({"", "1", "on", "true", "yes"})
_ENV_OFF = frozenset({"0", "off", "false", "no"})

# The feature that marks a lerobot-matt dataset (features.dataset_features always has it).
PROJECT_FEATURE = OBS_EGO_MAP


def enabled_by_env(environ: Any = None) -> bool:
    """Whether ``LEROBOT_MATT_LOADER_PATCH`` asks for the patch (default on); unknown values raise."""
    raw = (os.environ if environ is None else environ).get(ENV_VAR)
    if raw is None:
        return True
    value = raw.strip().lower()
    if value in _ENV_ON:
        return True
    if value in _ENV_OFF:
        return False
    raise ValueError(
        f"{ENV_VAR}={raw!r} is not understood: use 0/off/false/no to disable the lerobot-matt loader "
        "patch, or 1/on/true/yes (or leave it unset) to enable it"
    )


def is_project_reader(reader: DatasetReader) -> bool:
    """True for readers of this project's datasets (the ones the fast path is for)."""
    features = getattr(getattr(reader, "_meta", None), "features", None)
    return features is not None and PROJECT_FEATURE in features


class _Unsupported(Exception):
    """The column cannot be converted by the fast path; the caller falls back to LeRobot."""


def _leaf_values_and_shape(array: pa.Array) -> tuple[np.ndarray, tuple[int, ...]]:
    """Flatten a (nested, fixed-shape) Arrow array into its leaf values and the per-row shape."""
    if isinstance(array.type, pa.ExtensionType):
        array = array.storage
    shape: list[int] = []
    n_rows = len(array)
    while (
        pa.types.is_list(array.type)
        or pa.types.is_fixed_size_list(array.type)
        or (pa.types.is_large_list(array.type))
    ):
        if array.null_count:
            raise _Unsupported("null list entries")
        outer = len(array)
        array = array.flatten()  # respects slicing offsets, unlike .values
        if outer == 0 or len(array) % outer:
            raise _Unsupported("ragged lists")
        shape.append(len(array) // outer)
        if isinstance(array.type, pa.ExtensionType):
            array = array.storage
    if array.null_count:
        raise _Unsupported("null values")
    typ = array.type
    if not (pa.types.is_integer(typ) or pa.types.is_floating(typ) or pa.types.is_boolean(typ)):
        raise _Unsupported(f"leaf type {typ}")
    values = array.to_numpy(zero_copy_only=False)
    # Ragged inner lists would pass the divisibility check at one level but not overall.
    if values.size != n_rows * int(np.prod(shape, dtype=np.int64)):
        raise _Unsupported("ragged lists")
    return values, tuple(shape)


def _as_torch_like_lerobot(values: np.ndarray, n_rows: int, shape: tuple[int, ...]) -> torch.Tensor:
    """Reproduce ``torch.stack([torch.tensor(python_value) for row in rows])`` from numpy leaves."""
    if values.dtype == np.bool_:
        out = values
    elif np.issubdtype(values.dtype, np.integer):
        out = values.astype(np.int64, copy=False)
    elif np.issubdtype(values.dtype, np.floating):
        # torch.tensor(list of Python floats) rounds the float64 value to the default dtype.
        target = torch.empty((), dtype=torch.get_default_dtype()).numpy().dtype
        out = values.astype(np.float64, copy=False).astype(target)
    else:  # pragma: no cover - excluded by _leaf_values_and_shape
        raise _Unsupported(f"dtype {values.dtype}")
    out = np.ascontiguousarray(out)
    if not out.flags.writeable:
        out = out.copy()  # never hand out views of Arrow's (memory-mapped, read-only) buffers
    return torch.from_numpy(out.reshape((n_rows, *shape)))


def _column_rows(table: Any, key: str, rows: Sequence[int]) -> torch.Tensor:
    column: pa.ChunkedArray = table.column(key)
    row_idx = np.asarray(rows, dtype=np.int64)
    lo, hi = int(row_idx.min()), int(row_idx.max())
    # Delta windows are short runs of neighbouring rows (clamped at episode ends): one zero-copy slice
    # of the span is much cheaper than ChunkedArray.take, which is slow on nested extension arrays.
    if hi - lo + 1 <= 4 * len(row_idx):
        values, shape = _leaf_values_and_shape(column.slice(lo, hi - lo + 1).combine_chunks())
        per_row = int(np.prod(shape, dtype=np.int64))
        values = values.reshape(hi - lo + 1, per_row)[row_idx - lo].reshape(-1)
    else:
        pieces = [column.slice(int(r), 1).combine_chunks() for r in row_idx]
        values, shape = _leaf_values_and_shape(pa.concat_arrays(pieces))
    return _as_torch_like_lerobot(values, len(row_idx), shape)


def _column_names(reader: DatasetReader, hf_dataset: Any) -> tuple[str, ...]:
    """``hf_dataset.column_names``, read once per dataset object and cached on the reader: pyarrow
    rebuilds the list on every access (about 0.1 ms with our extension types, a third of a sample's
    loading time when read per sample)."""
    cached = getattr(reader, "_lerobot_matt_columns", None)
    if cached is None or cached[0] is not hf_dataset:
        cached = (hf_dataset, tuple(hf_dataset.column_names))
        reader._lerobot_matt_columns = cached  # type: ignore[attr-defined]
    return cached[1]


def fast_query_hf_dataset(self: DatasetReader, query_indices: dict[str, list[int]]) -> dict:
    """Drop-in replacement for ``DatasetReader._query_hf_dataset`` (same arguments, same results)."""
    if not is_project_reader(self):
        return _ORIGINAL_QUERY(self, query_indices)
    hf_dataset = self.hf_dataset
    if hf_dataset is None or getattr(hf_dataset, "_indices", None) is not None:
        return _ORIGINAL_QUERY(self, query_indices)
    table = hf_dataset.data
    columns = _column_names(self, hf_dataset)
    result: dict = {}
    fallback: dict[str, list[int]] = {}
    for key, q_idx in query_indices.items():
        if key in self._meta.video_keys:
            continue
        if key not in columns:
            fallback[key] = q_idx
            continue
        rows = (
            q_idx
            if self._absolute_to_relative_idx is None
            else [self._absolute_to_relative_idx[idx] for idx in q_idx]
        )
        try:
            result[key] = _column_rows(table, key, rows)
        except _Unsupported as exc:
            logger.debug("fast delta query falls back to LeRobot for %s: %s", key, exc)
            fallback[key] = q_idx
    if fallback:
        result.update(_ORIGINAL_QUERY(self, fallback))
    return result


# Columns LeRobot's get_item reads from the base row itself, so they are never dropped from it.
_BASE_ROW_COLUMNS = frozenset({"timestamp", "frame_index", "episode_index", "index", "task_index"})


class _BaseRowView:
    """Stands in for ``reader.hf_dataset`` inside ``get_item``: the integer row lookup skips the columns
    that the delta query overwrites anyway (LeRobot decodes the ego map once more for nothing there);
    every other access goes to the real dataset."""

    def __init__(self, real: Any, view: Any, skipped: frozenset[str], columns: tuple[str, ...]) -> None:
        self._real = real
        self._view = view
        self._skipped = skipped
        self._columns = columns  # real.column_names (_column_names: pyarrow rebuilds the list per access)

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, int | np.integer):
            row = self._view[int(key)]
            # Same keys in the same order as the full row; the skipped values are replaced by get_item.
            return {col: (None if col in self._skipped else row[col]) for col in self._columns}
        return self._real[key]

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real, name)


class _ReaderProxy:
    """The reader as seen by LeRobot's own ``get_item``, with ``hf_dataset`` swapped for a base-row view."""

    def __init__(self, reader: DatasetReader, hf_view: _BaseRowView) -> None:
        self._reader = reader
        self.hf_dataset = hf_view

    def __getattr__(self, name: str) -> Any:
        return getattr(self._reader, name)


def _base_row_view(reader: DatasetReader) -> _BaseRowView | None:
    hf_dataset = reader.hf_dataset
    if (
        reader.delta_indices is None
        or hf_dataset is None
        or getattr(hf_dataset, "_indices", None) is not None
    ):
        return None
    keys = tuple(reader.delta_indices)
    columns = _column_names(reader, hf_dataset)
    cached = getattr(reader, "_lerobot_matt_row_view", None)
    if cached is None or cached[0] is not hf_dataset or cached[1] != keys:
        skipped = frozenset(
            key
            for key in keys
            if key in columns and key not in reader._meta.video_keys and key not in _BASE_ROW_COLUMNS
        )
        # select_columns keeps the transform (hf_transform_to_torch), so the kept values are LeRobot's.
        view = hf_dataset.select_columns([c for c in columns if c not in skipped]) if skipped else None
        cached = (hf_dataset, keys, skipped, view)
        reader._lerobot_matt_row_view = cached  # type: ignore[attr-defined]
    _, _, skipped, view = cached
    if view is None:
        return None
    return _BaseRowView(hf_dataset, view, skipped, columns)


def fast_get_item(self: DatasetReader, idx: Any) -> dict:
    """``DatasetReader.get_item`` run unchanged, except that the base row omits the delta-query keys."""
    if not is_project_reader(self):
        return _ORIGINAL_GET_ITEM(self, idx)
    view = _base_row_view(self)
    if view is None:
        return _ORIGINAL_GET_ITEM(self, idx)
    return _ORIGINAL_GET_ITEM(_ReaderProxy(self, view), idx)  # type: ignore[arg-type]


def _rebuild_reader(cls: type[DatasetReader], state: dict[str, Any]) -> DatasetReader:
    """Unpickle a project ``DatasetReader``; reached through this module, so unpickling installs the
    patch (the parent had it installed, whatever the worker's environment says)."""
    apply()
    reader = object.__new__(cls)
    reader.__dict__.update(state)
    return reader


def _reduce_reader(self: DatasetReader, protocol: int) -> tuple[Any, ...]:
    # lerobot-train's DataLoader workers are spawned and never import the plugin: pickling the reader
    # through _rebuild_reader makes the worker import this module (and so apply the patch) first.
    # Other datasets' readers pickle exactly as without the plugin.
    if not is_project_reader(self):
        return _ORIGINAL_REDUCE_EX(self, protocol)
    # The per-reader caches (_lerobot_matt_*) hold tables and views; a worker rebuilds them on first use.
    state = {k: v for k, v in self.__dict__.items() if not k.startswith("_lerobot_matt_")}
    return (_rebuild_reader, (type(self), state))


def apply() -> None:
    """Install the fast query (idempotent), whatever ``LEROBOT_MATT_LOADER_PATCH`` says."""
    if getattr(DatasetReader._query_hf_dataset, _PATCH_FLAG, False):
        return
    setattr(fast_query_hf_dataset, _PATCH_FLAG, True)
    DatasetReader._query_hf_dataset = fast_query_hf_dataset  # type: ignore[method-assign]
    DatasetReader.get_item = fast_get_item  # type: ignore[method-assign]
    DatasetReader.__reduce_ex__ = _reduce_reader  # type: ignore[method-assign, assignment]


def remove() -> None:
    """Restore LeRobot's original methods (the equivalence and expiry tests, the loader benchmark)."""
    DatasetReader._query_hf_dataset = _ORIGINAL_QUERY  # type: ignore[method-assign]
    DatasetReader.get_item = _ORIGINAL_GET_ITEM  # type: ignore[method-assign]
    if "__reduce_ex__" in vars(DatasetReader):
        del DatasetReader.__reduce_ex__


def is_installed() -> bool:
    """Whether the patch is currently installed on ``DatasetReader``."""
    return bool(getattr(DatasetReader._query_hf_dataset, _PATCH_FLAG, False))


def install_from_env() -> bool:
    """Install the patch unless ``LEROBOT_MATT_LOADER_PATCH`` turns it off (``ValueError`` for an unknown
    value, before anything changes). Returns whether it is installed."""
    if enabled_by_env():
        apply()
    else:
        logger.debug("%s is off: LeRobot's DatasetReader is left unpatched", ENV_VAR)
    return is_installed()
