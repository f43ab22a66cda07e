"""The shipped model (``pretrained/matt_diff_cpu``) loads and reproduces its documented figures.

``pretrained/matt_diff_cpu/figures.json`` holds the figures of ``lerobot-matt evaluate`` on 2 seeds of a
held-out procedural plan (written when the model was exported, see docs/policy.md). Collisions and
freezes must match exactly; the metrics within a tolerance (targets +-1, explored +-0.1, NLL and entropy
+-15 %), because a different CPU may round the
network's float operations differently and the closed loop amplifies such differences.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

from lerobot_matt.pretrained import SHIPPED_MATT_DIFF, shipped_matt_diff, write_figures

FIGURES = SHIPPED_MATT_DIFF / "figures.json"


def test_shipped_model_is_small_and_complete() -> None:
    root = shipped_matt_diff()
    names = {p.name for p in root.iterdir()}
    needed = {"config.json", "model.safetensors", "policy_preprocessor.json", "policy_postprocessor.json"}
    assert needed <= names
    assert sum(p.stat().st_size for p in root.iterdir()) <= 20 * 2**20
    config = json.loads((root / "config.json").read_text())
    assert config["type"] == "matt_diff" and config["safe_sampling"] is True
    # Safe sampling's dynamics come from the training data's provenance (the reference preset).
    assert (config["safe_momentum"], config["safe_max_step_px"]) == (0.5, 10.0)


def test_20k_candidate_loads_with_the_shipped_sampling_settings() -> None:
    # The 20 000-step model of docs/policy.md section 12: a candidate to ship, not the shipped model.
    from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy

    root = SHIPPED_MATT_DIFF.parent / "matt_diff_cpu_20k"
    assert sum(p.stat().st_size for p in root.iterdir()) <= 20 * 2**20
    cfg = MattDiffPolicy.from_pretrained(root).config
    assert (cfg.sample_temperature, cfg.safe_sample_temperature) == (0.15, 1.0)
    assert cfg.fast_kernels and cfg.safe_sampling and (cfg.safe_momentum, cfg.safe_max_step_px) == (0.5, 10.0)


@pytest.mark.slow
def test_shipped_model_reproduces_its_figures(tmp_path: Path) -> None:
    expected = json.loads(FIGURES.read_text())
    model = tmp_path / "model"
    shutil.copytree(shipped_matt_diff(), model)
    got = json.loads(write_figures(model, tmp_path / "eval").read_text())
    assert {k: got[k] for k in ("map", "seeds", "protocol", "max_steps")} == {
        k: expected[k] for k in ("map", "seeds", "protocol", "max_steps")
    }
    for episode, want in zip(got["episodes"], expected["episodes"], strict=True):
        assert episode["collision_freeze"] == want["collision_freeze"] == 0.0
        assert episode["collision_terminated"] == want["collision_terminated"] == 0.0
        assert abs(episode["targets_ever_detected"] - want["targets_ever_detected"]) <= 1
        assert abs(episode["explored_fraction"] - want["explored_fraction"]) <= 0.1
        for key in ("nll", "entropy"):  # the paper's per-episode formulas (undetected slots count)
            assert math.isfinite(episode[key]) and abs(episode[key] - want[key]) <= 0.15 * abs(want[key]), key
