"""No torchcodec probe when a local LeRobot dataset has no video features, and one line when LeRobot probes.

What it changes: ``LeRobotDataset.__init__`` (``lerobot.datasets.lerobot_dataset``) is wrapped, and a
logging filter goes on LeRobot's ``lerobot.utils.import_utils`` logger. Written against lerobot 0.6.1
(torchcodec 0.11.1, torch 2.11).

Why: ``LeRobotDataset.__init__`` picks its video backend with ``get_safe_default_video_backend()``
*before* it reads the dataset's metadata. That function imports torchcodec; without FFmpeg's shared
libraries the import fails and LeRobot logs a ~100-line traceback (one attempt per FFmpeg version)
although our datasets store every feature in parquet and never decode a frame.

How: when the caller names no ``video_backend``, passes an explicit ``root`` and that root's
``meta/info.json`` lists no ``video`` feature, the wrapper passes ``video_backend="pyav"`` (the value
LeRobot falls back to itself; with no video feature it is never used). Every other call (a backend given,
no ``root`` so the Hub resolves the files, missing or unreadable metadata, any video feature) goes to
LeRobot unchanged, probe and warning included. ``lerobot-train`` probes once more on its own: draccus
evaluates ``DatasetConfig.video_backend``'s default factory while it builds the argument parser, before
any dataset is known and even when ``--dataset.video_backend`` is given. For that probe (and a dataset
that has videos) the filter shortens the "torchcodec is installed but cannot be loaded" warning to one
line naming the missing library, once per process; the decoder LeRobot picks is unchanged, and the full
text goes to this module's logger at DEBUG.

Waits for: the eager probe in ``__init__``: no upstream issue found; filed-as: none
(huggingface/lerobot#4176 / #4307 are about what ``get_safe_default_video_backend`` returns when
torchcodec cannot load, not about ``__init__`` calling it before it knows the features). The multi-line
warning: no upstream issue found; filed-as: none. Delete the wrapper when LeRobot no longer probes for a
dataset without video features, the filter when its warning is one line:
``tests/compat/test_video_probe_expiry.py`` fails then.

Installed by ``lerobot_matt.compat.install()`` when ``lerobot_matt`` is imported, which ``lerobot-train``
and ``lerobot-eval`` do through LeRobot's plugin discovery before they parse their arguments.
"""

from __future__ import annotations

import functools
import inspect
import json
import logging
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.datasets.utils import INFO_PATH

logger = logging.getLogger(__name__)

NO_VIDEO_BACKEND = "pyav"
PROBE_LOGGER = "lerobot.utils.import_utils"
_UNLOADABLE = "'torchcodec' is installed but cannot be loaded"
_MISSING_LIBRARY = re.compile(r"^OSError: (lib\S+?): cannot open shared object file", re.MULTILINE)
_PATCH_FLAG = "_lerobot_matt_no_video_probe"
_ORIGINAL_INIT: Callable[..., None] = LeRobotDataset.__init__
_SIGNATURE = inspect.signature(_ORIGINAL_INIT)


def has_no_video_features(root: str | Path) -> bool:
    """True iff ``root/meta/info.json`` exists, parses, and none of its features has dtype ``video``.

    Unreadable or unexpected metadata is not decided here (False): LeRobot reads it next and reports
    the problem itself.
    """
    try:
        info = json.loads((Path(root) / INFO_PATH).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    features = info.get("features") if isinstance(info, dict) else None
    if not isinstance(features, dict):
        return False
    return all(isinstance(ft, dict) and ft.get("dtype") != "video" for ft in features.values())


@functools.wraps(_ORIGINAL_INIT)
def _init_without_needless_probe(self: LeRobotDataset, *args: Any, **kwargs: Any) -> None:
    try:
        bound = _SIGNATURE.bind(self, *args, **kwargs)
    except TypeError:
        return _ORIGINAL_INIT(self, *args, **kwargs)  # LeRobot raises its own error for bad arguments
    arguments = bound.arguments
    root = arguments.get("root")
    if arguments.get("video_backend") is None and root is not None and has_no_video_features(root):
        arguments["video_backend"] = NO_VIDEO_BACKEND
        return _ORIGINAL_INIT(*bound.args, **bound.kwargs)
    return _ORIGINAL_INIT(self, *args, **kwargs)


class OneLineProbeWarning(logging.Filter):
    """Rewrites LeRobot's ~100-line "torchcodec cannot be loaded" warning into one line, once per
    process: LeRobot probes again on every call (lerobot-train parses its config twice) and the
    answer cannot change within a process."""

    def __init__(self) -> None:
        super().__init__()
        self.shown = False

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno != logging.WARNING or _UNLOADABLE not in str(record.msg):
            return True
        full = record.getMessage()
        logger.debug("%s", full)
        if self.shown:
            return False
        self.shown = True
        libraries = _MISSING_LIBRARY.findall(full)
        cause = f"none of {', '.join(libraries)} found" if libraries else full.strip().splitlines()[0]
        record.msg = (
            f"{_UNLOADABLE} ({cause}; torchcodec needs FFmpeg 4-8's shared libraries): LeRobot falls "
            f"back to 'pyav'. Full error at DEBUG level on logger {logger.name!r}."
        )
        record.args = ()
        return True


_FILTER = OneLineProbeWarning()


def apply() -> None:
    """Install the wrapper and the log filter (idempotent)."""
    probe_logger = logging.getLogger(PROBE_LOGGER)
    if _FILTER not in probe_logger.filters:
        probe_logger.addFilter(_FILTER)
    if getattr(LeRobotDataset.__init__, _PATCH_FLAG, False):
        return
    setattr(_init_without_needless_probe, _PATCH_FLAG, True)
    LeRobotDataset.__init__ = _init_without_needless_probe  # type: ignore[method-assign]


def remove() -> None:
    """Restore LeRobot's own ``__init__`` and warning (the tests)."""
    logging.getLogger(PROBE_LOGGER).removeFilter(_FILTER)
    LeRobotDataset.__init__ = _ORIGINAL_INIT  # type: ignore[method-assign]


def is_installed() -> bool:
    """Whether the ``__init__`` wrapper is installed on ``LeRobotDataset``."""
    return bool(getattr(LeRobotDataset.__init__, _PATCH_FLAG, False))
