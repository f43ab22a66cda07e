"""Factories shared by the world and env tests (small maps so every test stays fast)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lerobot_matt.envs.tracking_env import TrackingEnv
from lerobot_matt.envs.world import FloorPlanParams, OccupancyMap

SHARED_MAPS = Path(__file__).resolve().parents[2] / ".." / "shared" / "maps"
SMALL_PLAN = FloorPlanParams(min_side=300, max_side=380, outer_wall_px=10, min_room_px=100, max_room_px=220)


@pytest.fixture
def small_plan() -> FloorPlanParams:
    return SMALL_PLAN


@pytest.fixture
def shared_maps() -> Path:
    if not (SHARED_MAPS / "evaluation_map.png").is_file():
        pytest.skip(f"the paper maps are not available at {SHARED_MAPS}")
    return SHARED_MAPS


@pytest.fixture
def make_box_map() -> Callable[..., OccupancyMap]:
    """An open room with a ``border`` px wall and optional wall rectangles ``(x0, y0, x1, y1)``."""

    def make(
        width: int = 400,
        height: int = 300,
        border: int = 10,
        walls: tuple[tuple[int, int, int, int], ...] = (),
    ) -> OccupancyMap:
        free = np.zeros((height, width), dtype=bool)
        free[border : height - border, border : width - border] = True
        for x0, y0, x1, y1 in walls:
            free[y0:y1, x0:x1] = False
        return OccupancyMap(free=free, name="box")

    return make


@pytest.fixture
def make_env() -> Callable[..., TrackingEnv]:
    """A TrackingEnv on a small fixed procedural map (override any constructor argument)."""

    def make(**kwargs: Any) -> TrackingEnv:
        kwargs.setdefault("map", "procedural:3")
        kwargs.setdefault("floor_plan", SMALL_PLAN)
        return TrackingEnv(**kwargs)

    return make
