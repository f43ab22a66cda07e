"""Training presets for ``lerobot-train --config_path=<preset>``: ``cpu`` (the config defaults) and
``paper`` (the paper's sizes)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

PRESET_NAMES = ("cpu", "paper")


def preset_path(name: str) -> Path:
    """Absolute path of a preset JSON (a TrainPipelineConfig fragment without the dataset)."""
    if name not in PRESET_NAMES:
        raise ValueError(f"unknown preset {name!r}; choose one of {PRESET_NAMES}")
    return Path(__file__).resolve().with_name(f"{name}.json")


def policy_kwargs(name: str) -> dict[str, Any]:
    """The preset's ``policy`` section as MattDiffConfig keyword arguments (without ``type``)."""
    raw = json.loads(preset_path(name).read_text())["policy"]
    return {k: tuple(v) if isinstance(v, list) else v for k, v in raw.items() if k != "type"}
