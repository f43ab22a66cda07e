"""MATT-Diff through LeRobot's own factories and command-line tools (CPU, offline)."""

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
import torch
from lerobot.configs import FeatureType
from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
from lerobot.policies.factory import make_policy

from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK
from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy
from lerobot_matt.policies.matt_diff.presets import preset_path

from ..conftest import TINY, build_expert_dataset, fixed_observation, tiny_cli_flags

BIN = Path(sys.executable).parent
ENV = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


def run(cmd: list[str], cwd: Path) -> None:
    proc = subprocess.run(cmd, cwd=cwd, env=ENV, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{cmd[0]} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"


def test_make_policy_from_dataset_metadata(tiny_dataset: Callable[..., Path]) -> None:
    root = tiny_dataset()
    meta = LeRobotDatasetMetadata("local/matt_tiny", root=root)
    policy = make_policy(MattDiffConfig(device="cpu", safe_sampling=False), ds_meta=meta)
    assert isinstance(policy, MattDiffPolicy)
    assert policy.config.input_features[OBS_EGO_MAP].type is FeatureType.STATE


def test_safe_sampling_needs_recorded_dynamics(tiny_dataset: Callable[..., Path]) -> None:
    # The synthetic stand-in world records no env parameters, so safe sampling cannot know the dynamics.
    meta = LeRobotDatasetMetadata("local/matt_tiny", root=tiny_dataset())
    with pytest.raises(ValueError, match=r"safe_sampling needs \['safe_max_step_px', 'safe_momentum'"):
        make_policy(MattDiffConfig(device="cpu"), ds_meta=meta)


def test_dataset_without_a_feature_fails_at_construction(tiny_dataset: Callable[..., Path]) -> None:
    root = tiny_dataset(drop=OBS_TARGET_MASK)
    meta = LeRobotDatasetMetadata("local/matt_tiny", root=root)
    with pytest.raises(
        ValueError, match=r"missing input feature 'observation.target_mask' \(expected shape \(K,\)"
    ):
        make_policy(MattDiffConfig(device="cpu", safe_sampling=False), ds_meta=meta)


@pytest.mark.slow
def test_build_train_eval_with_lerobot_tools(tmp_path: Path) -> None:
    root = build_expert_dataset(tmp_path / "ds", "local/e2e")
    common = ["--dataset.repo_id=local/e2e", f"--dataset.root={root}", "--steps=2", "--batch_size=4"]
    common += ["--num_workers=0", "--log_freq=1", "--wandb.enable=false"]
    run(
        [
            str(BIN / "lerobot-train"),
            "--policy.type=matt_diff",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            *common,
            *tiny_cli_flags("matt_diff"),
            f"--output_dir={tmp_path / 'train'}",
        ],
        tmp_path,
    )
    ckpt = tmp_path / "train" / "checkpoints" / "last" / "pretrained_model"
    assert (ckpt / "model.safetensors").is_file() and (ckpt / "policy_preprocessor.json").is_file()
    # The preset route: --config_path with CLI overrides on top.
    run(
        [
            str(BIN / "lerobot-train"),
            f"--config_path={preset_path('cpu')}",
            *common,
            *tiny_cli_flags("matt_diff"),
            f"--output_dir={tmp_path / 'train_preset'}",
        ],
        tmp_path,
    )
    saved = json.loads((tmp_path / "train_preset/checkpoints/last/pretrained_model/config.json").read_text())
    assert saved["type"] == "matt_diff"
    assert saved["num_inference_steps"] == TINY["matt_diff"]["num_inference_steps"]

    run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={ckpt}",
            "--env.type=matt_tracking",
            "--env.episode_length=8",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--policy.device=cpu",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        tmp_path,
    )
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 1
    assert all(Path(p).is_file() for p in info["overall"]["video_paths"])

    # A fresh process that only imports lerobot_matt loads the checkpoint and gives the same actions.
    script = (
        "import sys, torch, lerobot_matt\n"
        "from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy\n"
        "p = MattDiffPolicy.from_pretrained(sys.argv[1])\n"
        "g = torch.Generator().manual_seed(0)\n"
        "b = {'observation.state': torch.tensor([[100.0, 80.0, 0.3]]),"
        " 'observation.targets': torch.rand(1, 6, 5, generator=g) * 100,"
        " 'observation.target_mask': torch.ones(1, 6),"
        " 'observation.ego_map': torch.rand(1, 4, 128, 128, generator=g)}\n"
        "torch.manual_seed(7)\n"
        "print(p.predict_action_chunk(b).flatten().tolist())\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script, str(ckpt)], env=ENV, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    fresh = torch.tensor(json.loads(proc.stdout.strip().splitlines()[-1]))
    local = MattDiffPolicy.from_pretrained(ckpt)
    torch.manual_seed(7)
    torch.testing.assert_close(
        local.predict_action_chunk(fixed_observation()).flatten(), fresh, rtol=0, atol=0
    )
