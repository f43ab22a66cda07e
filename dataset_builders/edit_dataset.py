"""LeRobot's ``lerobot-edit-dataset`` on our datasets: the same tool and arguments, with the fixes it needs.

Plain ``lerobot-edit-dataset`` cannot edit our datasets (LeRobot 0.6.1, datasets 4.8.5): its row selection
and concatenation go through pandas, where the Array2D/Array3D columns hit bugs in ``datasets``
(``pandas_array_fix``), and ``delete_episodes`` / ``split`` cannot aggregate (4, 1, 1) statistics of a
non-image feature (``nested_stats_fix``). ``lerobot-edit-dataset`` imports no plugin, so the fixes cannot
reach it from our package; :func:`edit_dataset` applies them in this process and runs LeRobot's own
``edit_dataset`` unchanged. Afterwards every dataset the operation wrote gets our statistics back
(``edited_stats.restore_stats``) and, when its sources carry our provenance, ``meta/matt_build.json``,
``meta/matt_episodes.jsonl`` and the card (``edit_provenance.carry_provenance``).
"""

from __future__ import annotations

import shlex
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lerobot_matt.dataset_builders import nested_stats_fix, pandas_array_fix
from lerobot_matt.dataset_builders.edit_provenance import carry_provenance
from lerobot_matt.dataset_builders.edited_stats import restore_stats
from lerobot_matt.dataset_builders.episode_meta_locations import fix_episode_meta_locations
from lerobot_matt.dataset_builders.provenance import BUILD_META

# The dataset_tools functions lerobot-edit-dataset calls for the operations that write new data; the
# others (remove_feature, modify_tasks, ...) run unchanged and get no post-processing.
_WRAPPED = ("delete_episodes", "split_dataset", "merge_datasets", "recompute_stats")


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


def _recording(module: Any, name: str, sink: list[EditResult]) -> Callable[..., Any]:
    original = getattr(module, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        out = original(*args, **kwargs)
        sink.extend(_results(name, args, kwargs, out))
        return out

    return wrapper


def edit_dataset(argv: Sequence[str]) -> list[EditResult]:
    """Run ``lerobot-edit-dataset`` with ``argv`` (its own arguments) and post-process what it wrote."""
    import draccus
    from lerobot.scripts import lerobot_edit_dataset as script

    pandas_array_fix.apply()
    nested_stats_fix.apply()
    cfg = draccus.parse(script.EditDatasetConfig, args=list(argv))
    written: list[EditResult] = []
    saved = {name: getattr(script, name) for name in _WRAPPED}
    try:
        for name in _WRAPPED:
            setattr(script, name, _recording(script, name, written))
        script.edit_dataset(cfg)
    finally:
        for name, fn in saved.items():
            setattr(script, name, fn)
    command = "lerobot-matt edit-dataset " + shlex.join(argv)
    for res in written:
        fix_episode_meta_locations(res.root)
        restore_stats(res.root)
        ours = [s for s in res.sources if (s / BUILD_META).is_file()]
        if ours and len(ours) != len(res.sources):
            missing = sorted(str(s) for s in res.sources if s not in ours)
            raise FileNotFoundError(f"{res.operation}: {BUILD_META} missing in {missing}")
        if ours:
            carry_provenance(res.sources, res.root, res.repo_id, res.operation, command)
    return written
