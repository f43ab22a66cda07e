"""Loading a dataset without video features does not probe torchcodec; every other load is LeRobot's."""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_matt.compat import video_probe
from lerobot_matt.dataset_builders.config import BuildConfig

from .conftest import REPO_ID


def _with_video_feature(root: Path) -> None:
    info_path = root / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    info["features"]["observation.images.cam"] = {"dtype": "video", "shape": [8, 8, 3], "names": None}
    info_path.write_text(json.dumps(info))


@pytest.fixture
def init_calls(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    """The arguments the wrapper hands to LeRobot's own __init__ (which is not run)."""
    calls: list[dict[str, Any]] = []

    def record(self: LeRobotDataset, *args: Any, **kwargs: Any) -> None:
        calls.append(video_probe._SIGNATURE.bind(self, *args, **kwargs).arguments)

    monkeypatch.setattr(video_probe, "_ORIGINAL_INIT", record)
    return calls


def test_the_wrapper_is_installed_by_importing_the_plugin() -> None:
    assert video_probe.is_installed()


def test_no_video_features_names_the_backend(
    built: Callable[..., BuildConfig], init_calls: list[dict[str, Any]]
) -> None:
    root = built(episodes=1).root
    LeRobotDataset(REPO_ID, root=root)
    LeRobotDataset(REPO_ID, str(root), episodes=[0])  # positional root, as a string
    assert [c["video_backend"] for c in init_calls] == ["pyav", "pyav"]
    assert init_calls[1]["episodes"] == [0]


def test_other_loads_reach_lerobot_unchanged(
    built: Callable[..., BuildConfig], init_calls: list[dict[str, Any]], tmp_path: Path
) -> None:
    root = built(episodes=1).root
    LeRobotDataset(REPO_ID, root=root, video_backend="torchcodec")  # the caller's choice wins
    LeRobotDataset(REPO_ID)  # no root: the Hub / cache resolves the files, LeRobot decides
    LeRobotDataset(REPO_ID, root=tmp_path / "nothing_here")  # no metadata yet
    _with_video_feature(root)
    LeRobotDataset(REPO_ID, root=root)  # a video feature: LeRobot's probe runs as before
    assert [c.get("video_backend") for c in init_calls] == ["torchcodec", None, None, None]


def test_has_no_video_features_reads_only_valid_metadata(tmp_path: Path) -> None:
    meta = tmp_path / "meta"
    meta.mkdir()
    assert not video_probe.has_no_video_features(tmp_path)  # missing
    (meta / "info.json").write_text("{not json")
    assert not video_probe.has_no_video_features(tmp_path)
    (meta / "info.json").write_text(json.dumps({"features": {"action": {"dtype": "float32"}}}))
    assert video_probe.has_no_video_features(tmp_path)
    (meta / "info.json").write_text(json.dumps({"features": {"v": {"dtype": "video"}}}))
    assert not video_probe.has_no_video_features(tmp_path)


@pytest.mark.slow
def test_a_fresh_process_loads_our_dataset_quietly(built: Callable[..., BuildConfig], tmp_path: Path) -> None:
    root = built(episodes=1).root
    script = (
        "import sys\n"
        "import lerobot_matt\n"
        "from lerobot.datasets.lerobot_dataset import LeRobotDataset\n"
        "ds = LeRobotDataset(sys.argv[1], root=sys.argv[2])\n"
        "item = ds[0]\n"
        "print(len(ds), sorted(item)[:2])\n"
    )
    env = {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "OMP_NUM_THREADS": "1",
        "HF_LEROBOT_HOME": str(tmp_path / "home"),
        "HF_DATASETS_CACHE": str(tmp_path / "datasets_cache"),
    }
    proc = subprocess.run(
        [sys.executable, "-c", script, REPO_ID, str(root)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert int(proc.stdout.split()[0]) > 0
    # LeRobot 0.6.1 writes a ~100-line torchcodec traceback here on a machine without FFmpeg.
    assert len(proc.stderr.splitlines()) <= 1, proc.stderr[-3000:]
    assert "torchcodec" not in proc.stderr


# LeRobot 0.6.1's warning (utils/import_utils.py, get_safe_default_video_backend), shortened.
_LEROBOT_WARNING = (
    "Could not load libtorchcodec. Likely causes:\n  1. FFmpeg is not properly installed\n"
    "[start of libtorchcodec loading traceback]\nFFmpeg version 8:\n"
    "OSError: libavutil.so.60: cannot open shared object file: No such file or directory\n"
    "FFmpeg version 7:\nOSError: libavutil.so.59: cannot open shared object file: No such file or directory\n"
    "[end of libtorchcodec loading traceback].\n'torchcodec' is installed but cannot be loaded (see the "
    "error above). Falling back to 'pyav' as a default decoder."
)


def test_lerobots_probe_warning_is_one_line_once(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setattr(video_probe._FILTER, "shown", False)
    probe_logger = logging.getLogger(video_probe.PROBE_LOGGER)
    with caplog.at_level(logging.DEBUG):
        probe_logger.warning(_LEROBOT_WARNING)
        probe_logger.warning(_LEROBOT_WARNING)  # LeRobot probes again: nothing new to say
        probe_logger.warning("'torchcodec' is not available in your platform, falling back to 'pyav'")
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 2
    assert warnings[0].getMessage().count("\n") == 0
    assert "none of libavutil.so.60, libavutil.so.59 found" in warnings[0].getMessage()
    assert warnings[1].getMessage().startswith("'torchcodec' is not available")  # other messages untouched
    debug = [r.getMessage() for r in caplog.records if r.name == video_probe.logger.name]
    assert debug == [_LEROBOT_WARNING, _LEROBOT_WARNING]  # the full text is kept at DEBUG level


@pytest.mark.slow
def test_lerobots_probe_gives_the_same_answer_in_one_line(tmp_path: Path) -> None:
    script = (
        "import sys\n"
        "if sys.argv[1] == 'plugin':\n"
        "    import lerobot_matt\n"
        "from lerobot.utils.import_utils import get_safe_default_video_backend\n"
        "print(get_safe_default_video_backend(), get_safe_default_video_backend())\n"
    )
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
    out = {}
    for mode in ("plain", "plugin"):
        proc = subprocess.run(
            [sys.executable, "-c", script, mode], env=env, capture_output=True, text=True, timeout=300
        )
        assert proc.returncode == 0, proc.stderr[-3000:]
        out[mode] = proc
    assert out["plugin"].stdout == out["plain"].stdout  # LeRobot's choice of decoder is unchanged
    assert len(out["plugin"].stderr.splitlines()) <= 1, out["plugin"].stderr[-3000:]
