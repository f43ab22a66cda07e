"""Training presets for ``lerobot-train --config_path=<preset>``: ``cpu`` (default sizes), ``paper``,
and ``cpu_legacy`` (the cpu sizes before the leaner map encoder; the benchmark baseline)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

PRESET_NAMES = ("cpu", "paper", "cpu_legacy")


def preset_path(name: str) -> Path:
    """Absolute path of a preset JSON (a TrainPipelineConfig fragment without the dataset)."""
    if name not in PRESET_NAMES:
        raise ValueError(f"unknown preset {name!r}; choose one of {PRESET_NAMES}")
    return Path(__file__).resolve().with_name(f"{name}.json")


def policy_kwargs(name: str) -> dict[str, Any]:
    """The preset's ``policy`` section as MattDiffConfig keyword arguments (without ``type``)."""
    raw = json.loads(preset_path(name).read_text())["policy"]
    return {k: tuple(v) if isinstance(v, list) else v for k, v in raw.items() if k != "type"}
