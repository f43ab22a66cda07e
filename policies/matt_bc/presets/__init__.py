"""Training presets for ``lerobot-train --config_path=<preset>``: ``cpu`` (the config defaults)."""

from __future__ import annotations

from pathlib import Path

PRESET_NAMES = ("cpu",)


def preset_path(name: str) -> Path:
    """Absolute path of a preset JSON (a TrainPipelineConfig fragment without the dataset)."""
    if name not in PRESET_NAMES:
        raise ValueError(f"unknown matt_bc preset {name!r}; choose one of {PRESET_NAMES}")
    return Path(__file__).resolve().with_name(f"{name}.json")
