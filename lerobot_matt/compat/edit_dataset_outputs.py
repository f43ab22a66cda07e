"""What LeRobot's ``lerobot-edit-dataset`` wrote: the datasets each operation created, recorded as it runs.

What it changes: for the duration of :func:`recording_outputs` only, the names ``delete_episodes``,
``split_dataset``, ``merge_datasets`` and ``recompute_stats`` in ``lerobot.scripts.lerobot_edit_dataset``
are wrapped; each wrapper calls LeRobot's function unchanged and records the dataset(s) it returned.
Written against lerobot 0.6.1.

Why: ``lerobot_edit_dataset.edit_dataset(cfg)`` and its ``handle_*`` functions return ``None``; where the
results went (``--new_repo_id``, ``--root``, split names, in-place edits with a backup) is decided inside
them. ``lerobot-matt edit-dataset`` must post-process exactly those folders (statistics, provenance,
``episode_meta_locations``), so it reads them off LeRobot's own return values instead of re-deriving
LeRobot's path rules.

Waits for: no upstream issue found; filed-as: none. Delete this module when ``edit_dataset`` returns the
datasets it wrote: ``tests/compat/test_edit_dataset_outputs_expiry.py`` fails then.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

# The dataset_tools functions lerobot-edit-dataset calls for the operations that write new data; the
# others (remove_feature, modify_tasks, ...) run unchanged and are not recorded.
WRAPPED = ("delete_episodes", "split_dataset", "merge_datasets", "recompute_stats")


@dataclass
class EditResult:
    operation: str
    repo_id: str
    root: Path
    sources: list[Path]


def _results(name: str, args: tuple[Any, ...], kwargs: dict[str, Any], out: Any) -> list[EditResult]:
    if name == "merge_datasets":
        sources = [Path(d.root) for d in (kwargs.get("datasets") or args[0])]
    else:
        sources = [Path((kwargs.get("dataset") or args[0]).root)]
    if name == "recompute_stats":
        sources = [Path(out.root)]  # copied (or edited in place) before the stats were recomputed
    outputs = out.values() if isinstance(out, dict) else [out]
    return [EditResult(name, ds.repo_id, Path(ds.root), sources) for ds in outputs]


def _recording(original: Callable[..., Any], name: str, sink: list[EditResult]) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        out = original(*args, **kwargs)
        sink.extend(_results(name, args, kwargs, out))
        return out

    return wrapper


@contextlib.contextmanager
def recording_outputs(script: ModuleType) -> Iterator[list[EditResult]]:
    """Within the block, every dataset ``script`` (``lerobot.scripts.lerobot_edit_dataset``) writes
    through :data:`WRAPPED` is appended to the yielded list; LeRobot's functions are restored after."""
    written: list[EditResult] = []
    saved = {name: getattr(script, name) for name in WRAPPED}
    try:
        for name, fn in saved.items():
            setattr(script, name, _recording(fn, name, written))
        yield written
    finally:
        for name, fn in saved.items():
            setattr(script, name, fn)
