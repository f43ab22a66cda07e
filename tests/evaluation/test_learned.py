"""Learned LeRobot policies through the evaluator: real (tiny, untrained) checkpoints on disk."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.policies.factory import get_policy_class, make_pre_post_processors
from lerobot.utils.constants import ACTION, OBS_STATE

import lerobot_matt  # noqa: F401  (registers matt_diff / matt_bc)
from lerobot_matt.evaluation.config import EvaluateConfig, EvaluationInputError, parse_methods
from lerobot_matt.evaluation.env_factory import make_eval_env
from lerobot_matt.evaluation.evaluation_episode import run_evaluation_episode
from lerobot_matt.evaluation.learned import LeRobotPolicyMethod
from lerobot_matt.evaluation.runner import evaluate
from lerobot_matt.policies.matt_bc.configuration_matt_bc import MattBcConfig
from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig
from lerobot_matt.policies.matt_diff.features import OBS_EGO_MAP, OBS_TARGET_MASK, OBS_TARGETS

from ..policies.tiny_policy import TINY_ENCODERS

_TINY: dict[str, dict[str, Any]] = {
    "matt_diff": {
        **TINY_ENCODERS,
        "down_dims": (16, 32),
        "diffusion_step_embed_dim": 16,
        "num_inference_steps": 2,
        # As a policy trained on a built dataset records them (the reference preset's dynamics).
        "safe_max_step_px": 10.0,
        "safe_momentum": 0.5,
        "safe_footprint_px": 5.0,
        "safe_px_per_cell": 2.0,
    },
    "matt_bc": {**TINY_ENCODERS, "head_hidden_dims": (32,)},
}


@pytest.fixture
def make_policy_checkpoint(tmp_path: Path) -> Callable[..., Path]:
    """save_pretrained of an untrained tiny policy plus its processors, as lerobot-train writes them."""

    def _make(policy_type: str, name: str, **overrides: Any) -> Path:
        torch.manual_seed(0)
        features = {
            OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(3,)),
            OBS_TARGETS: PolicyFeature(type=FeatureType.STATE, shape=(6, 5)),
            OBS_TARGET_MASK: PolicyFeature(type=FeatureType.STATE, shape=(6,)),
        }
        if overrides.get("use_map_encoder", True):
            features[OBS_EGO_MAP] = PolicyFeature(type=FeatureType.STATE, shape=(4, 128, 128))
        elif policy_type == "matt_diff":
            overrides.update(safe_sampling=False, clearance_input=False)  # they read the ego map
        cls = {"matt_diff": MattDiffConfig, "matt_bc": MattBcConfig}[policy_type]
        cfg = cls(
            input_features=features,
            output_features={ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(2,))},
            device="cpu",
            **{**_TINY[policy_type], **overrides},
        )
        path = tmp_path / name / "pretrained_model"
        get_policy_class(policy_type)(cfg).save_pretrained(path)
        stats = {ACTION: {"min": torch.full((2,), -10.0), "max": torch.full((2,), 10.0)}}
        for pipeline in make_pre_post_processors(cfg, dataset_stats=stats):
            pipeline.save_pretrained(path)
        return path

    return _make


def test_policy_episodes_are_reproducible(
    make_policy_checkpoint: Callable[..., Path], make_tiny_map: Callable[[int], Path]
) -> None:
    ckpt = make_policy_checkpoint("matt_diff", "md")
    env = make_eval_env(str(make_tiny_map(4)), "reference", 20)
    method = LeRobotPolicyMethod("matt_diff", ckpt, "cpu")
    a = run_evaluation_episode(env, method, method_name="matt_diff", seed=3, episode=0, max_steps=20)
    b = run_evaluation_episode(env, method, method_name="matt_diff", seed=3, episode=0, max_steps=20)
    np.testing.assert_array_equal(a.pose, b.pose)  # reset(seed) seeds the diffusion sampler
    assert np.abs(np.diff(a.pose[:, :2], axis=0)).max() > 0.0


def test_evaluate_learned_methods_end_to_end(
    make_policy_checkpoint: Callable[..., Path], make_tiny_map: Callable[[int], Path], tmp_path: Path
) -> None:
    md = make_policy_checkpoint("matt_diff", "md")
    nomap = make_policy_checkpoint("matt_diff", "nomap", use_map_encoder=False)
    bc = make_policy_checkpoint("matt_bc", "bc")
    cfg = EvaluateConfig(
        map_spec=str(make_tiny_map(4)),
        methods=parse_methods(f"matt_diff={md},matt_diff_nomap={nomap},bc={bc.parent},stationary"),
        seeds=(1,),
        max_steps=12,
        out_dir=tmp_path / "eval",
        n_snapshots=1,
        progress=False,
    )
    out = evaluate(cfg)
    assert [s.method for s in out.summaries] == ["matt_diff", "matt_diff_nomap", "bc", "stationary"]
    assert all(s.n_episodes == 1 for s in out.summaries)
    assert "| matt_diff_nomap |" in (tmp_path / "eval" / "results.md").read_text()
    # The meta ties each row to the weights and config it ran (bc given as its train output folder).
    meta = json.loads((tmp_path / "eval" / "results.json").read_text())["meta"]["methods"]
    for entry, folder in zip(meta, (md, nomap, bc), strict=False):
        assert (
            entry["weights_sha256"] == hashlib.sha256((folder / "model.safetensors").read_bytes()).hexdigest()
        )
        assert entry["config"] == json.loads((folder / "config.json").read_text())
    assert meta[3] == {"kind": "stationary", "checkpoint": None}


def test_nomap_checkpoint_is_refused_as_matt_diff(
    make_policy_checkpoint: Callable[..., Path], make_tiny_map: Callable[[int], Path], tmp_path: Path
) -> None:
    nomap = make_policy_checkpoint("matt_diff", "nomap", use_map_encoder=False)
    cfg = EvaluateConfig(
        map_spec=str(make_tiny_map(4)),
        methods=parse_methods(f"matt_diff={nomap}"),
        seeds=(1,),
        max_steps=5,
        out_dir=tmp_path / "eval",
        progress=False,
    )
    with pytest.raises(EvaluationInputError, match="evaluate it as 'matt_diff_nomap'"):
        evaluate(cfg)
