"""LeRobot env config ``--env.type=matt_tracking`` for ``lerobot-eval`` / ``lerobot-train``.

Builds ``gym.make("lerobot_matt/Tracking-v0", max_episode_steps=..., render_mode="rgb_array", **env_kwargs)``
in LeRobot's Sync/AsyncVectorEnv. The env observation keys map to the policy keys
``agent_pos -> observation.state``, ``targets -> observation.targets``,
``target_mask -> observation.target_mask``, ``ego_map -> observation.ego_map`` (LeRobot's
``preprocess_observation`` passes the extra keys through as ``observation.<key>``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_PREFIX, OBS_STATE

from lerobot_matt._registration import GYM_ID

_PACKAGE, _TASK = GYM_ID.split("/")


def _features(n_slots: int, ego_map_size: int) -> dict[str, PolicyFeature]:
    return {
        ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(2,)),
        "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(3,)),
        "targets": PolicyFeature(type=FeatureType.STATE, shape=(n_slots, 5)),
        "target_mask": PolicyFeature(type=FeatureType.STATE, shape=(n_slots,)),
        "ego_map": PolicyFeature(type=FeatureType.STATE, shape=(4, ego_map_size, ego_map_size)),
    }


def _features_map() -> dict[str, str]:
    return {
        ACTION: ACTION,
        "agent_pos": OBS_STATE,
        "targets": OBS_PREFIX + "targets",
        "target_mask": OBS_PREFIX + "target_mask",
        "ego_map": OBS_PREFIX + "ego_map",
    }


@EnvConfig.register_subclass("matt_tracking")
@dataclass
class MattTrackingEnvConfig(EnvConfig):
    """The tracking env for LeRobot.

    task: gym id suffix (``lerobot_matt/<task>``). fps: playback rate of the videos (dataset fps 10).
    episode_length: ``max_episode_steps`` (TimeLimit; LeRobot's rollout reads it). n_slots /
    ego_map_size: the observation shapes declared to LeRobot (must match the env).
    render_mode: ``rgb_array`` so lerobot-eval writes videos. env_kwargs: passed to the env constructor
    (e.g. the map or the parameter preset; see envs/tracking_env.py).
    """

    task: str | None = _TASK
    fps: int = 10
    episode_length: int = 1000
    n_slots: int = 6
    ego_map_size: int = 128
    render_mode: str = "rgb_array"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=_features_map)

    def __post_init__(self) -> None:
        if self.task != _TASK:
            raise ValueError(f"MattTrackingEnvConfig.task must be {_TASK!r}, got {self.task!r}")
        if self.episode_length <= 0:
            raise ValueError(f"MattTrackingEnvConfig.episode_length must be > 0, got {self.episode_length}")
        if self.n_slots <= 0:
            raise ValueError(f"MattTrackingEnvConfig.n_slots must be > 0, got {self.n_slots}")
        if self.ego_map_size <= 0:
            raise ValueError(f"MattTrackingEnvConfig.ego_map_size must be > 0, got {self.ego_map_size}")
        if self.render_mode not in ("rgb_array", "none"):
            raise ValueError(
                f"MattTrackingEnvConfig.render_mode must be 'rgb_array' or 'none', got {self.render_mode!r}"
            )
        reserved = {"max_episode_steps", "render_mode"} & set(self.env_kwargs)
        if reserved:
            raise ValueError(
                f"MattTrackingEnvConfig.env_kwargs must not set {sorted(reserved)}; "
                "use episode_length / render_mode"
            )
        # Shapes follow n_slots / ego_map_size unless given explicitly (e.g. from a saved config).
        if not self.features:
            self.features = _features(self.n_slots, self.ego_map_size)
        missing = set(self.features) - set(self.features_map)
        if missing:
            raise ValueError(f"MattTrackingEnvConfig.features_map lacks entries for {sorted(missing)}")

    @property
    def package_name(self) -> str:
        return _PACKAGE

    @property
    def gym_kwargs(self) -> dict[str, Any]:
        kwargs: dict[str, Any] = {"max_episode_steps": self.episode_length, **self.env_kwargs}
        if self.render_mode != "none":
            kwargs["render_mode"] = self.render_mode
        return kwargs
