"""Expiry of ``lerobot_matt/compat/nested_stats_fix.py``: LeRobot's ``delete_episodes`` still cannot
aggregate the (4, 1, 1) ego-map statistics it reads back from ``meta/episodes``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import ModuleType

from lerobot.datasets import dataset_tools

from lerobot_matt.compat import nested_stats_fix, pandas_array_fix

from .conftest import load


def test_delete_episodes_still_fails_on_per_channel_statistics(
    matt_dataset: Callable[..., Path], unpatched: Callable[[ModuleType], None], tmp_path: Path
) -> None:
    source = load(matt_dataset(episodes=3))
    unpatched(nested_stats_fix)
    unpatched(pandas_array_fix)
    pandas_array_fix.apply()  # a separate defect that would stop delete_episodes before the statistics
    try:
        dataset_tools.delete_episodes(source, [1], output_dir=tmp_path / "deleted", repo_id="t/deleted")
    except TypeError as exc:
        assert "sqrt" in str(exc), f"delete_episodes fails differently now: {exc!r}"
        return
    raise AssertionError(
        "upstream fixed the aggregation of (C, 1, 1) statistics of non-image features in "
        "delete_episodes / split: delete lerobot_matt/compat/nested_stats_fix.py"
    )
