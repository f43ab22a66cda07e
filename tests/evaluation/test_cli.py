"""``lerobot-matt evaluate`` through the real argument parser."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from lerobot_matt.cli.main import main


def test_cli_runs_and_prints_the_tables(
    make_tiny_map: Callable[[int], Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "eval"
    argv = ["evaluate", "--map", str(make_tiny_map(3)), "--methods", "stationary", "--seeds", "1-2"]
    argv += ["--max-steps", "10", "--out", str(out), "--no-progress", "--snapshots", "1"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "The paper's Table" in printed and "| stationary |" in printed
    assert (out / "results.md").is_file() and (out / "trajectories.png").is_file()


def test_cli_bad_method_exits_2_naming_it(
    make_tiny_map: Callable[[int], Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [
        "evaluate",
        "--map",
        str(make_tiny_map(3)),
        "--methods",
        "stationary,warp_drive",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 2
    assert "unknown method 'warp_drive'" in capsys.readouterr().err


def test_cli_episodes_must_fit_the_seeds(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = [
        "evaluate",
        "--map",
        "procedural:1",
        "--methods",
        "stationary",
        "--seeds",
        "1-3",
        "--episodes",
        "5",
    ]
    assert main([*argv, "--out", str(tmp_path)]) == 2
    assert "--episodes 5 exceeds the 3 seeds" in capsys.readouterr().err
