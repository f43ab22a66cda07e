"""The LeRobot env config ``matt_tracking``: features, gym kwargs, vector envs, observation mapping."""

import json

import gymnasium as gym
import numpy as np
import pytest
import torch
from lerobot.configs import FeatureType
from lerobot.envs.configs import EnvConfig
from lerobot.envs.utils import NEW_ROLLOUT_OPTION, env_to_policy_features, preprocess_observation
from lerobot.utils.constants import ACTION, OBS_STATE

import lerobot_matt  # noqa: F401  (registers matt_tracking)
from lerobot_matt.envs.episode_summary import EPISODE_METRICS
from lerobot_matt.envs.lerobot_config import MattTrackingEnvConfig


def test_registered_and_gym_id() -> None:
    assert EnvConfig.get_choice_class("matt_tracking") is MattTrackingEnvConfig
    cfg = MattTrackingEnvConfig()
    assert cfg.type == "matt_tracking"
    assert cfg.gym_id == "lerobot_matt/Tracking-v0"
    assert cfg.gym_kwargs == {"max_episode_steps": 1000, "render_mode": "rgb_array"}


def test_features_map_covers_features_and_yields_policy_keys() -> None:
    cfg = MattTrackingEnvConfig(n_slots=4)
    assert set(cfg.features) == set(cfg.features_map)
    pf = env_to_policy_features(cfg)
    assert pf[OBS_STATE].shape == (3,)
    assert pf["observation.targets"].shape == (4, 5)
    assert pf["observation.target_mask"].shape == (4,)
    assert pf["observation.ego_map"].shape == (4, 128, 128)
    assert pf[ACTION].type is FeatureType.ACTION and pf[ACTION].shape == (2,)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"episode_length": 0}, "episode_length"),
        ({"n_slots": 0}, "n_slots"),
        ({"task": "Other-v0"}, "task"),
        ({"env_kwargs": {"max_episode_steps": 5}}, "env_kwargs"),
        ({"render_mode": "human"}, "render_mode"),
        ({"video_size": 4}, "video_size"),
    ],
)
def test_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        MattTrackingEnvConfig(**kwargs)


# Async workers start through forkserver and re-import lerobot (~20 s): slow.
@pytest.mark.parametrize("use_async", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_vector_env_rollout_shapes(use_async: bool) -> None:
    cfg = MattTrackingEnvConfig(episode_length=3, video_size=64)
    vec = cfg.create_envs(n_envs=2, use_async_envs=use_async)["matt_tracking"][0]
    try:
        assert isinstance(vec, gym.vector.AsyncVectorEnv) == use_async
        obs, _ = vec.reset(seed=[1, 2], options={NEW_ROLLOUT_OPTION: True})
        assert vec.call("_max_episode_steps") == (3, 3)
        assert vec.get_attr("max_episode_steps") == (3, 3)  # the env's own limit follows episode_length
        assert all(isinstance(t, str) for t in vec.call("task_description"))
        frames = vec.call("render")
        # Procedural maps differ per seed; the frames share one shape so LeRobot can stack them.
        assert [f.shape for f in frames] == [(64, 64, 3), (64, 64, 3)]
        batch = preprocess_observation(obs)
        assert batch[OBS_STATE].shape == (2, 3)
        assert batch["observation.targets"].shape == (2, 6, 5)
        assert batch["observation.target_mask"].shape == (2, 6)
        assert batch["observation.ego_map"].shape == (2, 4, 128, 128)
        assert batch["observation.ego_map"].dtype == torch.float32
        done = np.zeros(2, dtype=bool)
        for _ in range(3):
            _, _, term, trunc, _ = vec.step(np.zeros((2, 2), dtype=np.float32))
            done |= term | trunc
        assert done.all()
        # Frozen after the end: the autoreset does not start a new episode (same frame shape as before).
        assert [f.shape for f in vec.call("render")] == [(64, 64, 3), (64, 64, 3)]
    finally:
        vec.close()


def test_episode_metrics_log_has_one_line_per_episode(tmp_path) -> None:
    log = tmp_path / "eval" / "episode_metrics.jsonl"
    log.parent.mkdir()
    log.write_text("a line of an earlier run\n")
    cfg = MattTrackingEnvConfig(episode_length=3, video_size=64, episode_metrics_path=log)
    vec = cfg.create_envs(n_envs=2)["matt_tracking"][0]
    try:
        vec.reset(seed=[5, 6], options={NEW_ROLLOUT_OPTION: True})
        for _ in range(5):  # two steps past the end: replayed terminal steps and absorbed autoresets
            _, _, _, _, info = vec.step(np.zeros((2, 2), dtype=np.float32))
    finally:
        vec.close()
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    assert [line["seed"] for line in lines] == [5, 6]
    assert all(line["steps"] == 3 and set(line) == {"seed", *EPISODE_METRICS} for line in lines)
    # What LeRobot's rollout reads: the final step's is_success, per sub-env.
    assert info["final_info"]["is_success"].tolist() == [line["is_success"] for line in lines]
