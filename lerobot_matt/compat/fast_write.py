"""Scoped speed-ups of LeRobot's ``save_episode`` for the builder's single writer process.

What it changes: for the duration of one :func:`fast_save_episode` call only (nothing stays patched),
``lerobot.datasets.dataset_writer.compute_episode_stats`` and ``.embed_images``, and
``datasets.arrow_dataset.generate_fingerprint``. Written against lerobot 0.6.1 and datasets 4.8.5.

Why: measured on a 200-frame episode (docs/benchmarks.md, "Build throughput"): 1.3 s in
``save_episode``, of which ``embed_images`` (a per-row ``datasets.map`` that is a no-op without image
features) took 0.53 s, the episode statistics 0.35 s and the ``datasets`` fingerprint (hashing the whole
in-memory episode table) 0.2 s. Inside :func:`fast_save_episode`:

* ``embed_images`` is skipped when the dataset has no image/video feature (it would change nothing);
* the statistics of the user features come from the worker (``dataset_episode.with_stats``); LeRobot
  still computes the bookkeeping columns (index, timestamp, ...) itself. Besides the time, LeRobot's own
  rule gives the ego map per-column statistics where the policies need per-channel ones;
* the in-memory episode table gets a random fingerprint (what ``datasets`` does with caching off).

Data files are identical to an unpatched ``save_episode``; the statistics too, except the ego map's,
which are per channel by design (tests/dataset_builders/test_fast_write.py).

Waits for: no upstream issue found for any of the three; filed-as: none. Delete a bypass when upstream
no longer does the work it skips (``embed_images`` maps rows of a dataset without images, ``from_dict``
hashes the table, ``compute_episode_stats`` reduces a (C, H, W) array feature over its last axis only),
the module when all three are gone: ``tests/compat/test_fast_write_expiry.py`` checks each.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import datasets.arrow_dataset as hf_arrow_dataset
import lerobot.datasets.dataset_writer as lerobot_writer
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset


@contextlib.contextmanager
def _patched(module: Any, name: str, value: Any) -> Iterator[None]:
    original = getattr(module, name)
    setattr(module, name, value)
    try:
        yield
    finally:
        setattr(module, name, original)


def fast_save_episode(dataset: LeRobotDataset, precomputed: dict[str, dict[str, np.ndarray]]) -> None:
    """``dataset.save_episode()`` with the statistics of ``precomputed``'s keys taken from it."""
    original_stats = lerobot_writer.compute_episode_stats
    features = dataset.meta.features

    def stats_with_precomputed(episode_data: dict, feats: dict, quantile_list: Any = None) -> dict:
        missing = {k: v for k, v in episode_data.items() if k not in precomputed}
        computed = original_stats(missing, feats, quantile_list)
        for key in precomputed:
            if key not in episode_data:
                raise KeyError(f"precomputed stats for {key!r}, which is not in the episode")
            n = len(episode_data[key])
            if int(np.asarray(precomputed[key]["count"]).reshape(-1)[0]) != n:
                raise ValueError(f"precomputed stats for {key!r} do not match the episode length {n}")
        # Same key order as LeRobot's own result: it fixes the column order of meta/episodes and stats.json.
        return {
            key: precomputed[key] if key in precomputed else computed[key]
            for key in episode_data
            if key in precomputed or key in computed
        }

    with contextlib.ExitStack() as stack:
        stack.enter_context(_patched(lerobot_writer, "compute_episode_stats", stats_with_precomputed))
        if not any(ft["dtype"] in ("image", "video") for ft in features.values()):
            stack.enter_context(_patched(lerobot_writer, "embed_images", lambda ds: ds))
        stack.enter_context(
            _patched(
                hf_arrow_dataset,
                "generate_fingerprint",
                lambda ds: hf_arrow_dataset.generate_random_fingerprint(),
            )
        )
        dataset.save_episode()
