"""Per-episode statistics of a multi-dimensional non-image feature, as LeRobot's dataset tools read them back.

What it changes: the name ``aggregate_stats`` in ``lerobot.datasets.dataset_tools`` (LeRobot's own
``lerobot.datasets.compute_stats.aggregate_stats`` is untouched), in the current process. Written against
lerobot 0.6.1 (datasets 4.8.5, pyarrow 26.0.1). Not installed at import: :func:`apply` is called by
``lerobot-matt edit-dataset`` (``dataset_builders/edit_dataset.py``) before it runs LeRobot's tool.

Why: ``delete_episodes`` and ``split`` (``lerobot.datasets.dataset_tools``) reload every kept episode's
``stats/<feature>/<stat>`` from ``meta/episodes`` and aggregate them. Parquet gives a (C, 1, 1) statistic
back as nested object arrays; LeRobot flattens those only for image and video features, so the ego map's
per-channel statistics (shape (4, 1, 1), ``dataset_episode.ego_map_stats``) reach ``aggregate_stats`` as
object arrays and it fails with ``TypeError: loop of ufunc does not support argument 0 of type
numpy.ndarray which has no callable sqrt method``.

How: the wrapper turns nested object arrays back into dense float arrays of their real shape, then calls
LeRobot's ``aggregate_stats``; every other value passes unchanged.

Waits for: no upstream issue found; filed-as: none. Delete this module when LeRobot's
``delete_episodes`` keeps a (C, 1, 1) statistic of a non-image feature:
``tests/compat/test_nested_stats_fix_expiry.py`` runs it unpatched on our dataset and fails then.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from lerobot.datasets import dataset_tools

_ORIGINAL: Callable[[list[dict[str, dict]]], dict[str, dict[str, np.ndarray]]] = dataset_tools.aggregate_stats
_FLAG = "_lerobot_matt_dense"


def dense(value: Any) -> Any:
    """A nested object array (arrays of arrays) as one float64 array; anything else unchanged."""
    if isinstance(value, np.ndarray) and value.dtype == object:
        return np.stack([np.asarray(dense(item), dtype=np.float64) for item in value])
    return value


def aggregate_dense_stats(stats_list: list[dict[str, dict]]) -> dict[str, dict[str, np.ndarray]]:
    return _ORIGINAL(
        [
            {key: {name: dense(v) for name, v in stats.items()} for key, stats in ep.items()}
            for ep in stats_list
        ]
    )


def apply() -> None:
    """Install the wrapper in ``lerobot.datasets.dataset_tools`` (idempotent)."""
    if is_installed():
        return
    setattr(aggregate_dense_stats, _FLAG, True)
    dataset_tools.aggregate_stats = aggregate_dense_stats  # type: ignore[assignment]


def remove() -> None:
    """Put LeRobot's own ``aggregate_stats`` back in ``dataset_tools``."""
    dataset_tools.aggregate_stats = _ORIGINAL


def is_installed() -> bool:
    return bool(getattr(dataset_tools.aggregate_stats, _FLAG, False))
