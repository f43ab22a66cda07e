"""End to end: `lerobot-train --policy.type=matt_bc` on a tiny dataset, then the checkpoint drives the env."""

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from lerobot_matt._registration import GYM_ID

from ..conftest import tiny_cli_flags


@pytest.mark.slow
def test_lerobot_train_two_steps_and_drive_the_env(tiny_dataset: Callable[..., Path], tmp_path: Path) -> None:
    from lerobot.envs.utils import preprocess_observation
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors

    root = tiny_dataset()
    out = tmp_path / "train"
    cmd = [
        sys.executable,
        "-m",
        "lerobot.scripts.lerobot_train",
        "--dataset.repo_id=local/matt_tiny",
        f"--dataset.root={root}",
        "--policy.type=matt_bc",
        "--policy.device=cpu",
        "--policy.n_obs_steps=2",
        "--policy.horizon=4",
        "--policy.n_action_steps=2",
        *tiny_cli_flags("matt_bc"),
        "--steps=2",
        "--batch_size=2",
        "--num_workers=0",
        "--save_freq=2",
        "--log_freq=1",
        "--env_eval_freq=0",
        "--wandb.enable=false",
        f"--output_dir={out}",
    ]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    ckpt = out / "checkpoints" / "last" / "pretrained_model"
    assert (ckpt / "model.safetensors").is_file() and (ckpt / "policy_preprocessor.json").is_file()

    policy = get_policy_class("matt_bc").from_pretrained(ckpt)
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(ckpt))
    tracking = gym.make(GYM_ID, map="procedural:3")
    obs, _ = tracking.reset(seed=0)
    policy.reset()
    for _ in range(3):
        batch = preprocess_observation({k: np.asarray(v)[None] for k, v in obs.items()})
        with torch.inference_mode():
            action = post(policy.select_action(pre(batch)))
        assert action.shape == (1, 2) and torch.isfinite(action).all()
        obs, *_ = tracking.step(action[0].numpy())
