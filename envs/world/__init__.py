"""The tracking world: pure numpy (no torch / lerobot imports). See docs/architecture.md for the API."""

from lerobot_matt.envs.world.agent import footprint_collides, step_agent, wrap_angle
from lerobot_matt.envs.world.ego_map import build_ego_map, visit_scale
from lerobot_matt.envs.world.floorplan import FloorPlanParams, generate_floor_plan
from lerobot_matt.envs.world.fov import FovResult, cast_rays, compute_fov, fov_polygon
from lerobot_matt.envs.world.loaders import load_houseexpo_json, load_map, load_png
from lerobot_matt.envs.world.occupancy import OccupancyMap, chamfer_distance, largest_component
from lerobot_matt.envs.world.params import (
    AgentParams,
    EgoMapParams,
    FovParams,
    KalmanParams,
    TargetParams,
    WorldParams,
)
from lerobot_matt.envs.world.raster import fill_polygon, points_in_polygon
from lerobot_matt.envs.world.simulation import StepResult, reset_world, step_world, update_fov
from lerobot_matt.envs.world.state import WorldState

__all__ = [
    "AgentParams",
    "EgoMapParams",
    "FloorPlanParams",
    "FovParams",
    "FovResult",
    "KalmanParams",
    "OccupancyMap",
    "StepResult",
    "TargetParams",
    "WorldParams",
    "WorldState",
    "build_ego_map",
    "cast_rays",
    "chamfer_distance",
    "compute_fov",
    "fill_polygon",
    "footprint_collides",
    "fov_polygon",
    "generate_floor_plan",
    "largest_component",
    "load_houseexpo_json",
    "load_map",
    "load_png",
    "points_in_polygon",
    "reset_world",
    "step_agent",
    "step_world",
    "update_fov",
    "visit_scale",
    "wrap_angle",
]
