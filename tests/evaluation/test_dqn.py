"""The DQN baseline through the evaluator (a checkpoint trained for a few hundred steps)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from lerobot_matt.evaluation.config import EvaluateConfig, parse_methods
from lerobot_matt.evaluation.runner import evaluate


@pytest.fixture(scope="module")
def dqn_checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    import torch

    from lerobot_matt.baselines.dqn_config import DqnConfig
    from lerobot_matt.baselines.dqn_training import train_dqn

    torch.set_num_threads(1)
    config = DqnConfig(
        maps=("procedural:3",),
        timesteps=200,
        seed=1,
        map_embed_dim=16,
        target_dim=16,
        net_arch=(16,),
        buffer_size=300,
        learning_starts=50,
        batch_size=8,
        max_episode_steps=100,
    )
    out = tmp_path_factory.mktemp("dqn") / "ckpt"
    train_dqn(config, out, progress=False)
    return out


def test_evaluate_dqn(dqn_checkpoint: Path, make_tiny_map: Callable[[int], Path], tmp_path: Path) -> None:
    cfg = EvaluateConfig(
        map_spec=str(make_tiny_map(5)),
        methods=parse_methods(f"dqn={dqn_checkpoint / 'model.zip'},stationary"),
        seeds=(1, 2),
        max_steps=15,
        out_dir=tmp_path / "eval",
        n_snapshots=1,
        progress=False,
    )
    out = evaluate(cfg)
    dqn = out.summaries[0]
    assert dqn.method == "dqn" and dqn.n_episodes == 2
    # The 16 DQN actions all move the agent (no "stay" action): it moves unless frozen at once.
    assert dqn.behaviour["path_length"].mean > 0.0
