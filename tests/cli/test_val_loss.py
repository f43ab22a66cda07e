"""``lerobot-matt val-loss``: the held-out loss of a checkpoint, with the batch a policy sees in training."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import torch
from lerobot.policies.factory import make_pre_post_processors
from lerobot.utils.constants import ACTION

from lerobot_matt.cli.val_loss import validation_loss
from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy

from ..policies.conftest import tiny_config, write_dataset


def checkpoint(path: Path, **overrides: Any) -> Path:
    torch.manual_seed(0)
    cfg = tiny_config("matt_diff", **overrides)
    MattDiffPolicy(cfg).save_pretrained(path)
    stats = {ACTION: {"min": torch.full((2,), -1.0), "max": torch.ones(2)}}
    for pipeline in make_pre_post_processors(cfg, dataset_stats=stats):
        pipeline.save_pretrained(path)
    return path


def test_loss_is_deterministic_and_sees_the_tasks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    root = write_dataset(tmp_path / "data", n_episodes=2, n_frames=20)
    ckpt = checkpoint(tmp_path / "ckpt")
    first = validation_loss(ckpt, root, windows=8, batch_size=4)
    assert first > 0 and first == validation_loss(ckpt, root, windows=8, batch_size=4)
    seen: list[list[str]] = []
    forward = MattDiffPolicy.forward

    def recording(self: MattDiffPolicy, batch: dict) -> Any:
        seen.append(list(batch["task"]))
        return forward(self, batch)

    monkeypatch.setattr(MattDiffPolicy, "forward", recording)
    validation_loss(ckpt, root, windows=8, batch_size=4)
    assert seen == [["frontier exploration"] * 4] * 2
