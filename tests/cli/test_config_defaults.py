"""Each CLI's option defaults are its config dataclass's defaults (one source for --max-steps etc.)."""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from lerobot_matt.baselines.dqn_config import DqnConfig
from lerobot_matt.cli.config_defaults import config_kwargs, field_default
from lerobot_matt.cli.main import build_parser
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.evaluation.config import EvaluateConfig, parse_methods


@pytest.fixture(scope="module")
def parser() -> argparse.ArgumentParser:
    return build_parser()


def test_build_dataset_with_only_required_options_is_the_dataclass_default(
    parser: argparse.ArgumentParser, tmp_path: Path
) -> None:
    from lerobot_matt.cli.build_dataset import config_from_args

    root = tmp_path / "ds"
    args = parser.parse_args(
        ["build-dataset", "--repo-id", "u/n", "--root", str(root), "--maps", "procedural", "--episodes", "2"]
    )
    assert config_from_args(args) == BuildConfig(repo_id="u/n", root=root, maps=("procedural",), episodes=2)
    for name in ("experts", "max_steps", "workers", "seed", "checkpoint_every", "source", "env_kwargs"):
        assert getattr(args, name) == field_default(BuildConfig, name), name


def test_train_dqn_with_only_required_options_is_the_dataclass_default(
    parser: argparse.ArgumentParser,
) -> None:
    from lerobot_matt.cli.train_dqn import config_from_args

    args = parser.parse_args(["train-dqn", "--map", "procedural:1", "--timesteps", "10", "--out", "x"])
    assert config_from_args(args) == DqnConfig(maps=("procedural:1",), timesteps=10)


def test_train_dqn_options_reach_the_config(parser: argparse.ArgumentParser) -> None:
    from lerobot_matt.cli.train_dqn import config_from_args

    args = parser.parse_args(
        "train-dqn --map procedural:1 --timesteps 10 --out x "
        "--preset paper --learning-rate 0.5 --buffer-size 7 --seed 4".split()
    )
    cfg = config_from_args(args)
    assert (cfg.env_preset, cfg.learning_rate, cfg.buffer_size, cfg.seed) == ("paper", 0.5, 7, 4)


def test_evaluate_with_only_required_options_is_the_dataclass_default(
    parser: argparse.ArgumentParser,
) -> None:
    from lerobot_matt.cli.evaluate import build_config

    args = parser.parse_args(["evaluate", "--map", "procedural:1", "--methods", "frontier"])
    cfg = build_config(args)
    assert cfg == EvaluateConfig(map_spec="procedural:1", methods=parse_methods("frontier"), seeds=cfg.seeds)


def test_perf_build_and_diagnose_share_the_build_defaults(parser: argparse.ArgumentParser) -> None:
    args = parser.parse_args(["perf", "build"])
    assert tuple(args.experts.split(",")) == field_default(BuildConfig, "experts")
    assert (args.seed, args.source) == (
        field_default(BuildConfig, "seed"),
        field_default(BuildConfig, "source"),
    )
    args = parser.parse_args(["diagnose", "--policy", "p", "--root", "r", "--episodes", "0"])
    assert args.max_steps == field_default(BuildConfig, "max_steps")


def test_help_shows_the_dataclass_default(
    parser: argparse.ArgumentParser, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        parser.parse_args(["build-dataset", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert f"steps per episode (default {field_default(BuildConfig, 'max_steps')})" in out


@dataclass
class _Cfg:
    a: int
    b: int = 2
    c: list[int] = field(default_factory=lambda: [1])


def test_field_default_and_config_kwargs() -> None:
    assert field_default(_Cfg, "b") == 2
    assert field_default(_Cfg, "c") == [1] and field_default(_Cfg, "c") is not field_default(_Cfg, "c")
    with pytest.raises(ValueError, match=r"_Cfg\.a has no default"):
        field_default(_Cfg, "a")
    with pytest.raises(ValueError, match="no field 'z'"):
        field_default(_Cfg, "z")
    args = argparse.Namespace(a=1, b=5, other=0)
    assert config_kwargs(args, _Cfg, b=9) == {"a": 1, "b": 9}
