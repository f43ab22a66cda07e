"""Make ``meta/stats.json`` meaningful for LeRobot's normalisation processors.

LeRobot computes array statistics over the last axis only, so a slot of the (K,) target mask that was
never detected has min == max == 0, which MIN_MAX turns into a constant -1 (notes section 2.3); the
same would happen to an ego-map channel that is constant. The ego-map statistics are already per
channel in decoded units (``episode.ego_map_stats``). The policy excludes both keys from normalisation
(docs/dataset.md); so that a processor that does apply MIN_MAX still maps them sensibly,
:func:`fix_stats` sets their min/max to the declared value range [0, 1]. Other keys are untouched.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_matt.dataset_builders.features import OBS_EGO_MAP, OBS_TARGET_MASK
from lerobot_matt.dataset_builders.provenance import write_json_atomic

STATS = Path("meta") / "stats.json"


def _unit_range(stats: dict[str, Any]) -> dict[str, Any]:
    out = dict(stats)
    out["min"] = np.zeros_like(np.asarray(stats["min"], dtype=np.float64)).tolist()
    out["max"] = np.ones_like(np.asarray(stats["max"], dtype=np.float64)).tolist()
    return out


def fix_stats(root: Path) -> dict[str, Any]:
    """Rewrite ``root/meta/stats.json`` in place (idempotent) and return the new statistics."""
    path = root / STATS
    with open(path) as fh:
        stats: dict[str, Any] = json.load(fh)
    for key in (OBS_EGO_MAP, OBS_TARGET_MASK):
        if key in stats:
            stats[key] = _unit_range(stats[key])
    write_json_atomic(path, stats)
    return stats
