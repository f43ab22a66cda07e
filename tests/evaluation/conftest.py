"""Factories for the evaluator tests: a tiny procedural map saved as PNG, fake checkpoints."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from lerobot_matt.envs.world import FloorPlanParams, generate_floor_plan

TINY_PLAN = FloorPlanParams(min_side=320, max_side=380, min_room_px=110, max_room_px=240)


@pytest.fixture
def make_tiny_map(tmp_path: Path) -> Callable[[int], Path]:
    """A seeded procedural floor plan of ~350 px, written as a 0/255 PNG the env can load."""

    def _make(seed: int = 0) -> Path:
        occ = generate_floor_plan(np.random.default_rng(seed), TINY_PLAN)
        path = tmp_path / f"tiny_{seed}.png"
        Image.fromarray(np.where(occ.free, 255, 0).astype(np.uint8)).save(path)
        return path

    return _make


@pytest.fixture
def make_fake_checkpoint(tmp_path: Path) -> Callable[..., Path]:
    """A directory that looks like a LeRobot ``pretrained_model`` (config.json + files), no real weights."""

    def _make(policy_type: str, name: str = "ckpt", **config: object) -> Path:
        path = tmp_path / name / "pretrained_model"
        path.mkdir(parents=True)
        (path / "config.json").write_text(json.dumps({"type": policy_type, **config}))
        (path / "model.safetensors").write_bytes(b"")
        (path / "policy_preprocessor.json").write_text("{}")
        return path

    return _make
