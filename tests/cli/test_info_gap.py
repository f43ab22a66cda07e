"""``lerobot-matt info-gap`` and ``lerobot-matt plot-explored`` through the real argument parser."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lerobot_matt.cli.main import main

PLAN = "procedural-tight:3"


def test_info_gap_writes_the_table_and_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "gap"
    argv = ["info-gap", "--maps", PLAN, "procedural-tight:4", "--seeds", "1", "--experts", "frontier,time"]
    assert main([*argv, "--max-steps", "30", "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "| frontier | procedural-tight | explore | 2 | 60 |" in printed
    data = json.loads((out / "info_gap.json").read_text())
    assert data["meta"]["ego_map"] == {"size": 128, "px_per_cell": 2}
    assert {e["plan"] for e in data["episodes"]} == {PLAN, "procedural-tight:4"}
    assert all(0.0 <= r["outside"] <= 1.0 for r in data["rows"])
    assert (out / "info_gap.md").read_text().startswith("# Information gap")


def test_info_gap_bad_expert_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["info-gap", "--maps", PLAN, "--seeds", "1", "--experts", "oracle", "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "InfoGapConfig.experts" in capsys.readouterr().err


def _evaluate(out: Path, methods: str, seeds: str = "1-2") -> None:
    argv = ["evaluate", "--map", PLAN, "--methods", methods, "--seeds", seeds, "--max-steps", "20"]
    assert main([*argv, "--out", str(out), "--no-progress", "--snapshots", "1"]) == 0


def test_plot_explored_from_evaluate_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _evaluate(tmp_path / "a", "frontier,stationary")
    assert (tmp_path / "a" / "explored_over_time.png").is_file()  # evaluate draws it too
    _evaluate(tmp_path / "b", "stationary")
    png = tmp_path / "fig" / "explored.png"
    capsys.readouterr()
    assert main(["plot-explored", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(png)]) == 0
    assert png.stat().st_size > 0
    summary = json.loads(png.with_suffix(".json").read_text())["summary"]
    # stationary is in both runs: each is labelled with its folder.
    assert list(summary) == ["frontier", "stationary (a)", "stationary (b)"]
    assert summary["stationary (a)"]["20"] == summary["stationary (b)"]["20"]
    assert summary["frontier"]["20"]["mean"] > summary["stationary (a)"]["20"]["mean"]
    assert "| frontier |" in capsys.readouterr().out


def test_plot_explored_refuses_runs_of_other_episodes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _evaluate(tmp_path / "a", "stationary", "1-2")
    _evaluate(tmp_path / "b", "stationary", "3-4")
    argv = ["plot-explored", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "x.png")]
    assert main(argv) == 2
    assert "seeds [3, 4] differs" in capsys.readouterr().err
