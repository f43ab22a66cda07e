"""LeRobot env config ``--env.type=matt_tracking`` for ``lerobot-eval`` / ``lerobot-train``.

Builds ``gym.make("lerobot_matt/Tracking-v0", max_episode_steps=..., render_mode="rgb_array", **env_kwargs)``
in LeRobot's Sync/AsyncVectorEnv. The env observation keys map to the policy keys
``agent_pos -> observation.state``, ``targets -> observation.targets``,
``target_mask -> observation.target_mask``, ``ego_map -> observation.ego_map`` (LeRobot's
``preprocess_observation`` passes the extra keys through as ``observation.<key>``).

``pc_success`` in ``eval_info.json`` follows the env's success rule (envs/episode_summary.py), read from
``info["is_success"]`` on the last step. LeRobot 0.6.1 writes nothing else from ``info`` into
``eval_info.json`` (its schema is fixed: rewards, successes, video paths), so the paper's per-episode
metrics go through the one hook an env config has, ``create_envs``: with
``--env.episode_metrics_path=FILE.jsonl`` every sub-env appends one JSON line per episode (docs/
evaluation_in_lerobot.md).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.envs.utils import NEW_ROLLOUT_OPTION, FreezeAfterEpisodeEnd
from lerobot.utils.constants import ACTION, OBS_PREFIX, OBS_STATE

from lerobot_matt._registration import GYM_ID
from lerobot_matt.envs.world import validation as check

_PACKAGE, _TASK = GYM_ID.split("/")


class _ConsumeRolloutOption(gym.Wrapper):
    """Drops LeRobot's ``NEW_ROLLOUT_OPTION`` (read by FreezeAfterEpisodeEnd above this wrapper) before it
    reaches TrackingEnv.reset, which rejects options it does not know."""

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        if options:
            options = {k: v for k, v in options.items() if k != NEW_ROLLOUT_OPTION} or None
        return self.env.reset(seed=seed, options=options)


class _EpisodeMetricsLog(gym.Wrapper):
    """Appends one JSON line per finished episode to ``path``: the reset seed, then the env's
    ``episode_metrics`` (success, mean NLL / entropy / RMSE, explored fraction, collision ending).

    It sits below FreezeAfterEpisodeEnd, so the replayed terminal steps and the absorbed autoresets
    never reach it: one line per real episode. Each line is one ``write`` in append mode, so the
    worker processes of an AsyncVectorEnv can share the file.
    """

    def __init__(self, env: gym.Env, path: Path) -> None:
        super().__init__(env)
        self.path = path
        self._seed: int | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        self._seed = seed
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            # A TimeLimit shorter than the env's own limit truncates without the env knowing.
            metrics = info.get("episode_metrics") or self.env.unwrapped.episode_metrics()  # type: ignore[attr-defined]
            line = json.dumps({"seed": self._seed, **metrics}) + "\n"
            with self.path.open("a", encoding="utf-8") as fh:
                fh.write(line)
        return obs, reward, terminated, truncated, info


class _FixedSizeRender(gym.Wrapper):
    """Letterboxes ``render()`` into a (size, size, 3) uint8 canvas (nearest-neighbour downscale).

    LeRobot stacks the frames of all sub-envs and of a whole episode into one array, so every frame must
    have one shape whatever the map size (procedural maps differ per episode), and keeps them in RAM
    (1000 frames of a 1285 x 686 map would be 2.6 GB per env).
    """

    def __init__(self, env: gym.Env, size: int) -> None:
        super().__init__(env)
        self.size = size

    def render(self) -> Any:
        rendered = self.env.render()
        if rendered is None:
            return None
        frame = np.asarray(rendered)
        h, w = frame.shape[:2]
        scale = min(self.size / h, self.size / w, 1.0)
        nh, nw = max(1, round(h * scale)), max(1, round(w * scale))
        rows = np.minimum((np.arange(nh) / scale).astype(np.int64), h - 1)
        cols = np.minimum((np.arange(nw) / scale).astype(np.int64), w - 1)
        canvas = np.zeros((self.size, self.size, 3), dtype=np.uint8)
        top, left = (self.size - nh) // 2, (self.size - nw) // 2
        canvas[top : top + nh, left : left + nw] = frame[rows][:, cols]
        return canvas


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
    render_mode: ``rgb_array`` so lerobot-eval writes videos. video_size: side of the square video
    frames. env_kwargs: passed to the env constructor
    (e.g. the map or the parameter preset; see envs/tracking_env.py).
    episode_metrics_path: a ``.jsonl`` file (rewritten by every ``create_envs``) that gets one line per
    finished episode: ``seed`` (LeRobot's ``--seed`` + the episode index) and the env's
    ``episode_metrics``. None (default): no file.
    """

    task: str | None = _TASK
    fps: int = 10
    episode_length: int = 1000
    n_slots: int = 6
    ego_map_size: int = 128
    render_mode: str = "rgb_array"
    video_size: int = 384
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    episode_metrics_path: Path | None = None
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=_features_map)

    def __post_init__(self) -> None:
        if self.task != _TASK:
            raise ValueError(f"MattTrackingEnvConfig.task must be {_TASK!r}, got {self.task!r}")
        check.each_field(self, check.positive_int, "episode_length", "n_slots", "ego_map_size")
        check.int_at_least("MattTrackingEnvConfig", "video_size", self.video_size, 16)
        check.one_of("MattTrackingEnvConfig", "render_mode", self.render_mode, ("rgb_array", "none"))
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

    def create_envs(
        self, n_envs: int, use_async_envs: bool = False
    ) -> dict[str, dict[int, gym.vector.VectorEnv]]:
        """Like EnvConfig.create_envs, plus LeRobot's FreezeAfterEpisodeEnd on every sub-env (and the
        episode-metrics log when ``episode_metrics_path`` is set).

        Without the freeze, SAME_STEP autoreset starts a new episode (a new procedural map of another size)
        on the last step, so the rendered frames of one episode differ in shape and the video fails.
        """
        gym_id, kwargs, checker, size, log_path = (
            self.gym_id,
            self.gym_kwargs,
            self.disable_env_checker,
            self.video_size,
            self.episode_metrics_path,
        )
        if gym_id not in gym.registry:
            raise gym.error.NameNotFound(f"gym id {gym_id!r} is not registered; import lerobot_matt first")
        if log_path is not None:
            log_path = Path(log_path)
            log_path.parent.mkdir(parents=True, exist_ok=True)
            log_path.write_text("", encoding="utf-8")

        def make_one() -> gym.Env:
            env = gym.make(gym_id, disable_env_checker=checker, **kwargs)
            # gym.make consumes max_episode_steps for its TimeLimit (what LeRobot's rollout reads); the env
            # has its own limit of the same name, kept equal so an episode_length > 1000 is honoured.
            env.unwrapped.max_episode_steps = kwargs["max_episode_steps"]  # type: ignore[attr-defined]
            inner: gym.Env = _ConsumeRolloutOption(env)
            if log_path is not None:
                inner = _EpisodeMetricsLog(inner, log_path)
            return FreezeAfterEpisodeEnd(_FixedSizeRender(inner, size))

        fns = [make_one for _ in range(n_envs)]
        autoreset = gym.vector.AutoresetMode.SAME_STEP
        vec: gym.vector.VectorEnv
        if use_async_envs and n_envs > 1:
            vec = gym.vector.AsyncVectorEnv(fns, autoreset_mode=autoreset, context="forkserver")
        else:
            vec = gym.vector.SyncVectorEnv(fns, autoreset_mode=autoreset)
        return {self.type: {0: vec}}

    @property
    def gym_kwargs(self) -> dict[str, Any]:
        kwargs: dict[str, Any] = {"max_episode_steps": self.episode_length, **self.env_kwargs}
        if self.render_mode != "none":
            kwargs["render_mode"] = self.render_mode
        return kwargs
