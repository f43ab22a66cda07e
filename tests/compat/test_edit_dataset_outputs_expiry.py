"""Expiry of ``lerobot_matt/compat/edit_dataset_outputs.py``: LeRobot's ``edit_dataset`` still returns
nothing about the datasets it wrote."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import draccus
from lerobot.scripts import lerobot_edit_dataset as script

from lerobot_matt.compat import nested_stats_fix, pandas_array_fix

from .conftest import REPO_ID


def test_edit_dataset_still_returns_none(
    matt_dataset: Callable[..., Path], unpatched: Callable[[ModuleType], None], tmp_path: Path
) -> None:
    root = matt_dataset(episodes=3)
    # Separate defects that would stop the operation before it returns (restored after the test).
    for module in (pandas_array_fix, nested_stats_fix):
        unpatched(module)
        module.apply()
    cfg = draccus.parse(
        script.EditDatasetConfig,
        args=[
            f"--repo_id={REPO_ID}",
            f"--root={root}",
            "--new_repo_id=t/deleted",
            f"--new_root={tmp_path / 'deleted'}",
            "--operation.type=delete_episodes",
            "--operation.episode_indices=[1]",
        ],
    )
    result = script.edit_dataset(cfg)
    assert (tmp_path / "deleted" / "meta" / "info.json").is_file()  # the operation ran and wrote
    assert result is None, (
        f"upstream fixed it: lerobot_edit_dataset.edit_dataset returns what it wrote ({result!r}): use "
        "that and delete lerobot_matt/compat/edit_dataset_outputs.py"
    )
