"""Expiry of ``lerobot_matt/compat/loader_patch.py``: LeRobot's own reader still decodes the ego map for
keys that do not need it.

The spy counts, per transform call, the rows of ``observation.ego_map`` that ``datasets`` decodes through
``hf_transform_to_torch``; nothing is timed. The delta window of the ego map itself needs
``len(EGO_DELTAS)`` rows per sample, nothing else does.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import ModuleType

from lerobot.datasets.dataset_reader import DatasetReader
from lerobot.utils.constants import ACTION

from lerobot_matt.compat import loader_patch
from lerobot_matt.dataset_builders.features import OBS_EGO_MAP

from .conftest import load

EGO_DELTAS = [-0.1, 0.0]
DELTAS = {OBS_EGO_MAP: EGO_DELTAS, ACTION: [0.0, 0.1, 0.2, 0.3]}


def _ego_rows_decoded(reader: DatasetReader) -> list[int]:
    """Wraps the reader's transform; returns the list the ego-map row counts of its calls go to."""
    fmt = reader.hf_dataset.format
    transform = fmt["format_kwargs"]["transform"]
    decoded: list[int] = []

    def spy(batch: dict) -> dict:
        decoded.append(len(batch[OBS_EGO_MAP]) if OBS_EGO_MAP in batch else 0)
        return transform(batch)

    reader.hf_dataset.set_transform(spy, columns=fmt["columns"], output_all_columns=fmt["output_all_columns"])
    return decoded


def test_a_delta_query_of_the_action_still_decodes_the_ego_map(
    matt_dataset: Callable[..., Path], unpatched: Callable[[ModuleType], None]
) -> None:
    unpatched(loader_patch)
    ds = load(matt_dataset(episodes=1), delta_timestamps=DELTAS)
    decoded = _ego_rows_decoded(ds.reader)
    ds.reader._query_hf_dataset({ACTION: [2, 3, 4, 5]})
    assert sum(decoded) > 0, (
        "upstream fixed the whole-row decode of delta queries (huggingface/lerobot#2895, #4314): delete "
        "fast_query_hf_dataset from lerobot_matt/compat/loader_patch.py (the whole file once "
        "test_a_sample_decodes_the_ego_map_more_often_than_its_window fails too)"
    )


def test_a_sample_decodes_the_ego_map_more_often_than_its_window(
    matt_dataset: Callable[..., Path], unpatched: Callable[[ModuleType], None]
) -> None:
    unpatched(loader_patch)
    ds = load(matt_dataset(episodes=1), delta_timestamps=DELTAS)
    decoded = _ego_rows_decoded(ds.reader)
    ds.reader.get_item(5)
    # 0.6.1: the base row (1) + the ego window (2) + the action window's whole rows (4).
    assert sum(decoded) > len(EGO_DELTAS), (
        f"upstream decodes the ego map only for its own window ({decoded}): LeRobot's get_item and delta "
        "query need no help: delete lerobot_matt/compat/loader_patch.py"
    )
