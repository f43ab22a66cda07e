"""One place that registers the gym env, the LeRobot env config and the LeRobot policies."""

import importlib
import importlib.util
import logging

logger = logging.getLogger(__name__)

GYM_ID = "lerobot_matt/Tracking-v0"

# Modules whose import registers a LeRobot config (draccus choice). Each is imported if it exists,
# so a partial checkout still registers what it has; a module that exists but fails raises.
_LEROBOT_MODULES = (
    "lerobot_matt.envs.lerobot_config",
    "lerobot_matt.policies.matt_diff.configuration_matt_diff",
    "lerobot_matt.policies.matt_bc.configuration_matt_bc",
    "lerobot_matt.dataset_builders.loader_patch",
    "lerobot_matt.dataset_builders.video_probe",
)


def register_gym() -> None:
    import gymnasium as gym

    if GYM_ID not in gym.registry:
        gym.register(id=GYM_ID, entry_point="lerobot_matt.envs.tracking_env:TrackingEnv")


def register_all() -> None:
    register_gym()
    for name in _LEROBOT_MODULES:
        try:
            spec = importlib.util.find_spec(name)
        except ModuleNotFoundError:
            spec = None
        if spec is None:
            continue
        importlib.import_module(name)
