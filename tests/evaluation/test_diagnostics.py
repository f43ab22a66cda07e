"""lerobot-matt diagnose's building blocks: the recorded episode is rebuilt exactly from its provenance
(the expert replayed closed loop retraces itself with zero action error), and the wall-distance bins."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_matt.cli.val_loss import train_losses
from lerobot_matt.evaluation.diagnostics import (
    StepRows,
    episode_arrays,
    episode_provenance,
    open_loop,
    replay_episode,
)
from lerobot_matt.evaluation.methods import ExpertMethod


@pytest.mark.slow
def test_expert_retraces_its_own_recorded_episode(build_tiny_dataset: Callable[..., Path]) -> None:
    root = build_tiny_dataset(
        "t/diag",
        maps=("procedural-roomy:3",),
        experts=("frontier",),
        max_steps=25,
        seed=4,
        env_kwargs={"preset": "reference", "collision_mode": "block"},
    )
    provenance = episode_provenance(root)
    dataset = LeRobotDataset("t/diag", root=root)
    path = episode_arrays(dataset, 0)[OBS_STATE]
    rows = StepRows()
    result = replay_episode(ExpertMethod("frontier"), provenance[0], path, rows, max_steps=25)
    assert result.steps == 25 and result.blocked_steps == 0
    assert result.mean_path_gap_px < 1e-3  # the rebuilt env reproduces the recorded states
    assert max(rows.error) == 0.0  # the expert's action is its own label
    assert len(rows.wall_dist) == 25 and min(rows.wall_dist) > 0


def test_bins_cover_every_frame() -> None:
    rows = StepRows()
    for wall, err in [(1.0, 0.5), (5.0, 0.1), (5.5, 0.3), (30.0, 0.2)]:
        rows.add(wall, np.array([err, 0.0]), np.zeros(2))
    binned = {r["bin_px"]: r for r in rows.binned()}
    assert binned["[0, 4)"]["frames"] == 1 and binned["[4, 8)"]["frames"] == 2
    assert abs(binned["[4, 8)"]["mean_error"] - 0.2) < 1e-12
    assert binned["[8, 12)"]["mean_error"] is None
    assert binned["all"]["frames"] == sum(r["frames"] for r in rows.binned()[:-1]) == 4


def test_train_losses_count_log_lines(tmp_path: Path) -> None:
    log = tmp_path / "train.log"
    lines = [
        f"INFO 2026 ot_train.py:641 step:{s} smpl:1K ep:1 epch:0.1 loss:{loss} grdn:1 lr:1e-4"
        for s, loss in (("100", 0.5), ("200", 0.4), ("1K", 0.3))
    ]
    log.write_text("Training: 10%\r" + "\n".join(lines) + "\n")
    assert train_losses(log, log_freq=100) == [(100, 0.5), (200, 0.4), (300, 0.3)]


class _SampleIndexPolicy:
    """Fake policy: the n-th draw of every window is the action (n / 4, 0), so best-of-N is computable."""

    def __init__(self, samples: int) -> None:
        from types import SimpleNamespace

        self.samples = samples
        self.config = SimpleNamespace(n_obs_steps=2, input_features={OBS_STATE: None})

    def predict_action_chunk(self, batch: dict) -> torch.Tensor:
        rows = batch[OBS_STATE].shape[0]
        assert batch[OBS_STATE].shape[1] == 2 and rows % self.samples == 0
        draw = torch.arange(self.samples).repeat_interleave(rows // self.samples).float() / 4
        chunk = torch.zeros(rows, 4, 2)
        chunk[:, :, 0] = draw[:, None]
        return chunk


def test_open_loop_best_of_samples(build_tiny_dataset: Callable[..., Path]) -> None:
    root = build_tiny_dataset(
        "t/diag_n", maps=("procedural-roomy:3",), experts=("frontier",), max_steps=20, seed=4
    )
    dataset = LeRobotDataset("t/diag_n", root=root)
    labels = episode_arrays(dataset, 0)[ACTION]
    draws = np.stack([np.array([n / 4, 0.0]) for n in range(4)])  # (N, 2)
    one, best = StepRows(), StepRows()
    open_loop(_SampleIndexPolicy(4), lambda x: x, dataset, [0], one, samples=4, best_rows=best)
    np.testing.assert_allclose(one.error, np.linalg.norm(labels, axis=-1), atol=1e-6)  # draw 0 = (0, 0)
    expected_best = np.linalg.norm(labels[None] - draws[:, None], axis=-1).min(axis=0)
    np.testing.assert_allclose(best.error, expected_best, atol=1e-6)
    assert len(best.wall_dist) == len(labels) and best.wall_dist == one.wall_dist
    with pytest.raises(ValueError, match="samples=4 needs best_rows"):
        open_loop(_SampleIndexPolicy(4), lambda x: x, dataset, [0], StepRows(), samples=4)
