"""Expiry of ``lerobot_matt/compat/video_probe.py``: LeRobot still probes torchcodec for a dataset without
video features, and its probe warning still carries the loader's error text on lines of its own."""

from __future__ import annotations

import importlib
import importlib.util
import logging
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import lerobot.datasets.lerobot_dataset as lerobot_dataset
import pytest
from lerobot.utils import import_utils

from lerobot_matt.compat import video_probe

from .conftest import REPO_ID


def test_lerobot_probes_the_video_backend_for_a_dataset_without_videos(
    matt_dataset: Callable[..., Path],
    unpatched: Callable[[ModuleType], None],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    root = matt_dataset(episodes=1)
    assert video_probe.has_no_video_features(root)
    unpatched(video_probe)
    assert hasattr(lerobot_dataset, "get_safe_default_video_backend"), (
        "LeRobot's lerobot_dataset no longer calls get_safe_default_video_backend: check whether "
        "LeRobotDataset still probes torchcodec for a dataset without videos; if not, upstream fixed the "
        "needless probe: delete _init_without_needless_probe from lerobot_matt/compat/video_probe.py"
    )
    probes: list[bool] = []

    def probe() -> str:
        probes.append(True)
        return "pyav"

    monkeypatch.setattr(lerobot_dataset, "get_safe_default_video_backend", probe)
    lerobot_dataset.LeRobotDataset(REPO_ID, root=root)
    assert probes, (
        "upstream fixed the needless probe: LeRobotDataset no longer asks for a video backend when the "
        "dataset has no video feature: delete _init_without_needless_probe from "
        "lerobot_matt/compat/video_probe.py"
    )


def test_lerobots_probe_warning_puts_the_loader_error_on_lines_of_its_own(
    unpatched: Callable[[ModuleType], None],
    monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
) -> None:
    if importlib.util.find_spec("torchcodec") is None:
        pytest.skip("torchcodec is not installed: LeRobot takes its one-line 'not available' branch")
    unpatched(video_probe)
    real_import = importlib.import_module
    # What torchcodec raises without FFmpeg's libraries: one attempt per FFmpeg version, line by line.
    error = OSError(
        "Could not load libtorchcodec.\nFFmpeg version 8:\n"
        "libavutil.so.60: cannot open shared object file: No such file or directory"
    )

    def torchcodec_cannot_load(name: str, package: str | None = None) -> Any:
        if name == "torchcodec":
            raise error
        return real_import(name, package)

    monkeypatch.setattr(import_utils.importlib, "import_module", torchcodec_cannot_load)
    with caplog.at_level(logging.WARNING, logger=video_probe.PROBE_LOGGER):
        assert import_utils.get_safe_default_video_backend() == "pyav"
    warnings = [r.getMessage() for r in caplog.records if r.name == video_probe.PROBE_LOGGER]
    assert len(warnings) == 1, warnings
    assert video_probe._UNLOADABLE in warnings[0], (
        f"LeRobot's probe warning has new wording ({warnings[0]!r}): OneLineProbeWarning in "
        "lerobot_matt/compat/video_probe.py no longer recognises it; if the warning is one line now, "
        "upstream fixed it: delete OneLineProbeWarning, else update its pattern"
    )
    assert str(error) in warnings[0], (
        "upstream fixed the multi-line probe warning (it no longer repeats the loader's error text line "
        f"by line: {warnings[0]!r}): delete OneLineProbeWarning from lerobot_matt/compat/video_probe.py"
    )
