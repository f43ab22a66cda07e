"""A few hundred DQN steps on small procedural maps, then the checkpoint round trip."""

import json
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import DQN

from lerobot_matt.baselines.discrete_actions import ACTION_TABLE
from lerobot_matt.baselines.dqn_checkpoint import META_FILE, MODEL_FILE, load_dqn_policy, read_checkpoint
from lerobot_matt.baselines.dqn_config import DqnConfig
from lerobot_matt.baselines.dqn_observation import dqn_observation
from lerobot_matt.baselines.dqn_training import train_dqn


def _observations(make_env: Callable[..., gym.Env], n: int = 25) -> list[dict[str, np.ndarray]]:
    env = make_env("procedural:5")
    obs, _ = env.reset(seed=2)
    out = [obs]
    rng = np.random.default_rng(1)
    for _ in range(n - 1):
        obs, _, term, trunc, _ = env.step(ACTION_TABLE[int(rng.integers(16))] / 10.0)
        out.append(obs)
        if term or trunc:
            obs, _ = env.reset()
    return out


def test_training_writes_a_checkpoint_with_metadata(trained_checkpoint: Path) -> None:
    assert (trained_checkpoint / MODEL_FILE).is_file()
    meta = json.loads((trained_checkpoint / META_FILE).read_text())
    assert meta["type"] == "dqn" and meta["config"]["maps"] == ["procedural-roomy:3", "procedural-roomy:4"]
    assert 300 <= meta["training"]["timesteps_done"] < 310 and meta["training"]["env_steps_per_s"] > 0
    ckpt = read_checkpoint(trained_checkpoint / MODEL_FILE)  # the zip path works too
    assert ckpt.directory == trained_checkpoint and ckpt.config.seed == 7 and ckpt.max_step_px == 10.0


def test_loaded_policy_is_deterministic_and_matches_the_saved_model(
    trained_checkpoint: Path, make_env: Callable[..., gym.Env]
) -> None:
    torch.manual_seed(123)  # the greedy action must not depend on any RNG
    policy = load_dqn_policy(trained_checkpoint)
    again = load_dqn_policy(trained_checkpoint)
    raw = DQN.load(str(trained_checkpoint / MODEL_FILE), device="cpu", custom_objects={"buffer_size": 1})
    observations = _observations(make_env)
    actions = [policy.act(o) for o in observations]
    for obs, action in zip(observations, actions, strict=True):
        assert action.shape == (2,) and action.dtype == np.float32
        np.testing.assert_array_equal(action, again.act(obs))
        np.testing.assert_array_equal(action, policy.act(obs))
        index, _ = raw.predict(dqn_observation(obs, 2), deterministic=True)
        np.testing.assert_array_equal(action, ACTION_TABLE[int(index)] / np.float32(10.0))
    assert all(np.abs(a).max() <= 1.0 for a in actions)  # env actions, fractions of max_step


def test_loaded_policy_is_an_evaluator_method(
    trained_checkpoint: Path, make_env: Callable[..., gym.Env]
) -> None:
    from lerobot_matt.evaluation.method_protocol import Method

    policy = load_dqn_policy(trained_checkpoint)
    assert isinstance(policy, Method)
    env = make_env()
    obs, _ = env.reset(seed=0)
    policy.reset(0)
    np.testing.assert_array_equal(policy.act(obs, env), policy.act(obs))


def test_training_moved_the_q_network(
    trained_checkpoint: Path, make_dqn_config: Callable[..., DqnConfig]
) -> None:
    from lerobot_matt.baselines.dqn_training import build_model

    trained = load_dqn_policy(trained_checkpoint).model.q_net.state_dict()
    fresh = build_model(
        DqnConfig.from_dict(read_checkpoint(trained_checkpoint).config.to_dict())
    ).q_net.state_dict()
    assert any(not torch.equal(trained[k], fresh[k]) for k in trained)


def test_same_seed_same_training(make_dqn_config: Callable[..., DqnConfig], tmp_path: Path) -> None:
    cfg = make_dqn_config(timesteps=120, learning_starts=40)
    train_dqn(cfg, tmp_path / "a", progress=False)
    train_dqn(cfg, tmp_path / "b", progress=False)
    a = load_dqn_policy(tmp_path / "a").model.q_net.state_dict()
    b = load_dqn_policy(tmp_path / "b").model.q_net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(FileExistsError):
        train_dqn(cfg, tmp_path / "a", progress=False)


def test_bad_checkpoints_name_the_culprit(tmp_path: Path, trained_checkpoint: Path) -> None:
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_checkpoint(tmp_path / "nope")
    lerobot_dir = tmp_path / "pretrained_model"
    lerobot_dir.mkdir()
    (lerobot_dir / "config.json").write_text('{"type": "matt_bc"}')
    with pytest.raises(ValueError, match="LeRobot policy checkpoint"):
        read_checkpoint(lerobot_dir)
    other = tmp_path / "other"
    other.mkdir()
    meta = json.loads((trained_checkpoint / META_FILE).read_text())
    (other / META_FILE).write_text(json.dumps({**meta, "type": "ppo"}))
    with pytest.raises(ValueError, match="type 'ppo'"):
        read_checkpoint(other)
    (other / META_FILE).write_text(json.dumps(meta))
    with pytest.raises(FileNotFoundError, match=MODEL_FILE):
        read_checkpoint(other)
    (other / META_FILE).write_text(json.dumps({**meta, "action_table": ACTION_TABLE[::-1].tolist()}))
    (other / MODEL_FILE).write_bytes(b"")
    with pytest.raises(ValueError, match="action table"):
        read_checkpoint(other)
    (other / META_FILE).write_text(json.dumps({**meta, "format_version": 1}))
    with pytest.raises(ValueError, match="format_version"):
        read_checkpoint(other)
