"""Make ``meta/stats.json`` meaningful for LeRobot's normalisation processors.

LeRobot computes array statistics over the last axis only: the (4, 128, 128) ego map gets 128
"per-column" statistics of the raw uint8 codes, and a slot of the (K,) target mask that was never
detected has min == max == 0, which MIN_MAX turns into a constant -1 (notes section 2.3). The policy
excludes both keys from normalisation (docs/CONTRACT.md); so that any processor that does apply MIN_MAX
still maps them sensibly, :func:`fix_stats` sets their min/max to the declared value range [0, 1] and
expresses the ego-map statistics in the decoded float units (codes / 255). Other keys are untouched.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from lerobot_matt.dataset_builders.features import EGO_LEVELS, OBS_EGO_MAP, OBS_TARGET_MASK
from lerobot_matt.dataset_builders.provenance import write_json_atomic

STATS = Path("meta") / "stats.json"


def _fixed(stats: dict[str, Any], scale: float) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, values in stats.items():
        if name == "count":
            out[name] = values
        elif name == "min":
            out[name] = [0.0 for _ in values]
        elif name == "max":
            out[name] = [1.0 for _ in values]
        else:
            out[name] = [float(v) / scale for v in values]
    return out


def fix_stats(root: Path) -> dict[str, Any]:
    """Rewrite ``root/meta/stats.json`` in place (once, on LeRobot's raw statistics) and return them."""
    path = root / STATS
    with open(path) as fh:
        stats: dict[str, Any] = json.load(fh)
    if OBS_EGO_MAP in stats:
        stats[OBS_EGO_MAP] = _fixed(stats[OBS_EGO_MAP], float(EGO_LEVELS))
    if OBS_TARGET_MASK in stats:
        stats[OBS_TARGET_MASK] = _fixed(stats[OBS_TARGET_MASK], 1.0)
    write_json_atomic(path, stats)
    return stats
