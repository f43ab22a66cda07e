"""Factory fixtures for the expert tests: synthetic grids, procedural maps and world envs."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest

from lerobot_matt.dataset_builders.experts import ExpertParams
from lerobot_matt.dataset_builders.experts.grid import PlanningGrid
from lerobot_matt.dataset_builders.experts.params import FollowerParams, FrontierParams, GridParams

MAPS_DIR = Path(__file__).resolve().parents[3] / ".." / "shared" / "maps"
# Fixed erosion levels (the 8 px margin relaxed to 4 and 0 px), RRT* on 4 px cells and the frontier test
# without the interface: the code paths the adaptive-margin defaults do not take.
FIXED_MARGIN = ExpertParams(
    grid=GridParams(cell=4, coarse_cell=4, adaptive_margin=False, planner="rrt"),
    follower=FollowerParams(min_lookahead=24.0),
    frontier=FrontierParams(interface=False),
)


def _dist(free: np.ndarray) -> np.ndarray:
    return cv2.distanceTransform(free.astype(np.uint8), cv2.DIST_L2, 5)


@pytest.fixture
def make_free() -> Callable[..., np.ndarray]:
    """Synthetic free maps: 'rooms' (two rooms and a door), 'split' (two disconnected rooms),
    'gap' (two rooms joined by a corridor narrower than the safety margin), 'open'."""

    def factory(kind: str = "rooms", h: int = 160, w: int = 240) -> np.ndarray:
        free = np.zeros((h, w), dtype=bool)
        free[6:-6, 6:-6] = True
        if kind in ("rooms", "split", "gap"):
            free[:, w // 2 - 4 : w // 2 + 4] = False
        if kind == "rooms":
            free[h // 2 - 25 : h // 2 + 25, w // 2 - 4 : w // 2 + 4] = True
        if kind == "gap":
            free[h // 2 - 9 : h // 2 + 9, w // 2 - 4 : w // 2 + 4] = True
        return free

    return factory


@pytest.fixture
def make_grid(make_free: Callable[..., np.ndarray]) -> Callable[..., PlanningGrid]:
    def factory(kind: str = "rooms", params: ExpertParams | None = None) -> PlanningGrid:
        free = make_free(kind)
        return PlanningGrid(free, _dist(free), (params or ExpertParams()).grid)

    return factory


@pytest.fixture
def make_occupancy(make_free: Callable[..., np.ndarray]) -> Callable[..., object]:
    """An env ``OccupancyMap``: a synthetic kind, ``small:SEED`` (a ~550 px procedural floor plan) or a map
    spec (``procedural:SEED`` or a png)."""

    def factory(spec: str = "small:1") -> object:
        from lerobot_matt.envs.world import FloorPlanParams, OccupancyMap, generate_floor_plan, load_map

        if spec.startswith("small:"):
            rng = np.random.default_rng(int(spec.split(":")[1]))
            return generate_floor_plan(rng, FloorPlanParams(min_side=500, max_side=600))

        if spec in ("rooms", "split", "gap", "open"):
            free = make_free(spec)
            return OccupancyMap(free=free, dist=_dist(free).astype(np.float32), name=spec)
        return load_map(spec)

    return factory


@pytest.fixture
def make_env(make_occupancy: Callable[..., object]) -> Callable[..., object]:
    """A ``WorldEnv`` with the reference dynamics (momentum 0.5, heading smoothing 0.3), block mode."""

    def factory(spec: str = "small:1", **agent_kw: object) -> object:
        from lerobot_matt.dataset_builders.experts.expert_episode import WorldEnv
        from lerobot_matt.envs.world import AgentParams, WorldParams

        kw = {"momentum": 0.5, "heading_smoothing": 0.3, "collision_mode": "block", **agent_kw}
        return WorldEnv(make_occupancy(spec), WorldParams(agent=AgentParams(**kw)))  # type: ignore[arg-type]

    return factory


@pytest.fixture
def maps_dir() -> Path:
    if not MAPS_DIR.is_dir():
        pytest.skip(f"the paper maps are not available at {MAPS_DIR}")
    return MAPS_DIR
