"""Bad evaluator input fails in validation, before any episode runs, and names the culprit."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from lerobot_matt.evaluation import runner
from lerobot_matt.evaluation.config import EvaluateConfig, EvaluationInputError, parse_methods


@pytest.fixture
def no_episodes(monkeypatch: pytest.MonkeyPatch) -> list[object]:
    """Replace the rollout by a spy; a test passes only if it is never called."""
    calls: list[object] = []

    def spy(*args: object, **kwargs: object) -> None:
        calls.append(args)
        raise AssertionError("an episode ran although the input was invalid")

    monkeypatch.setattr(runner, "run_evaluation_episode", spy)
    return calls


def _evaluate(map_spec: str | Path, methods: str, out: Path) -> None:
    cfg = EvaluateConfig(
        map_spec=str(map_spec),
        methods=parse_methods(methods),
        seeds=(1,),
        max_steps=5,
        out_dir=out,
        progress=False,
    )
    runner.evaluate(cfg)


def test_unknown_method(
    make_tiny_map: Callable[[int], Path], tmp_path: Path, no_episodes: list[object]
) -> None:
    with pytest.raises(EvaluationInputError, match=r"unknown method 'teleport'.*known methods"):
        _evaluate(make_tiny_map(0), "stationary,teleport", tmp_path / "out")
    assert not no_episodes and not (tmp_path / "out").exists()


def test_missing_checkpoint(
    make_tiny_map: Callable[[int], Path], tmp_path: Path, no_episodes: list[object]
) -> None:
    missing = tmp_path / "nowhere"
    with pytest.raises(EvaluationInputError, match=f"'matt_diff' does not exist: {missing}"):
        _evaluate(make_tiny_map(0), f"stationary,matt_diff={missing}", tmp_path / "out")
    assert not no_episodes


def test_checkpoint_of_another_policy_type(
    make_tiny_map: Callable[[int], Path],
    make_fake_checkpoint: Callable[..., Path],
    tmp_path: Path,
    no_episodes: list[object],
) -> None:
    bc = make_fake_checkpoint("matt_bc", name="bc_run")
    with pytest.raises(EvaluationInputError, match=r"type 'matt_bc', expected 'matt_diff'"):
        _evaluate(make_tiny_map(0), f"matt_diff={bc}", tmp_path / "out")
    nomap = make_fake_checkpoint("matt_diff", name="nomap_run", use_map_encoder=False)
    with pytest.raises(EvaluationInputError, match="use_map_encoder=False; evaluate it as 'matt_diff_nomap'"):
        _evaluate(make_tiny_map(0), f"matt_diff={nomap}", tmp_path / "out")
    with pytest.raises(EvaluationInputError, match=r"checkpoint of 'dqn'.*not a DQN checkpoint"):
        _evaluate(make_tiny_map(0), f"dqn={bc}", tmp_path / "out")
    assert not no_episodes


def test_training_output_dir_resolves_to_its_last_checkpoint(
    make_fake_checkpoint: Callable[..., Path],
) -> None:
    from lerobot_matt.evaluation.learned import validate_policy_checkpoint

    ckpt = make_fake_checkpoint("matt_bc", name="train/checkpoints/last")
    train_dir = ckpt.parents[2]
    assert validate_policy_checkpoint("bc", train_dir) == ckpt


def test_checkpoint_arity(
    make_tiny_map: Callable[[int], Path], tmp_path: Path, no_episodes: list[object]
) -> None:
    with pytest.raises(EvaluationInputError, match="'bc' needs a checkpoint"):
        _evaluate(make_tiny_map(0), "bc", tmp_path / "out")
    with pytest.raises(EvaluationInputError, match="'stationary' takes no checkpoint"):
        _evaluate(make_tiny_map(0), f"stationary={tmp_path}", tmp_path / "out")
    assert not no_episodes


@pytest.mark.parametrize("content", [None, b"not a png at all"])
def test_map_that_does_not_load(tmp_path: Path, no_episodes: list[object], content: bytes | None) -> None:
    path = tmp_path / "broken.png"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(EvaluationInputError, match=f"map '{path}' does not load"):
        _evaluate(path, "stationary", tmp_path / "out")
    assert not no_episodes


def test_unseeded_procedural_map_is_refused(tmp_path: Path, no_episodes: list[object]) -> None:
    with pytest.raises(EvaluationInputError, match="map 'procedural' does not load"):
        _evaluate("procedural", "stationary", tmp_path / "out")
