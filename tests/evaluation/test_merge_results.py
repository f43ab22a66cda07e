"""Two evaluate runs over disjoint seeds, merged, give the files of one run over all 4 episodes."""

from __future__ import annotations

import csv
import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from lerobot_matt.cli.main import main
from lerobot_matt.evaluation.config import EvaluateConfig, EvaluationInputError, parse_methods
from lerobot_matt.evaluation.merge_results import merge_runs
from lerobot_matt.evaluation.runner import evaluate


def _config(map_path: Path, out: Path, seeds: tuple[int, ...]) -> EvaluateConfig:
    return EvaluateConfig(
        map_spec=str(map_path),
        methods=parse_methods("stationary,frontier"),
        seeds=seeds,
        protocol="reference",
        max_steps=30,
        workers=1,
        out_dir=out,
        n_snapshots=2,
        progress=False,
    )


def _episodes(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(fh)]


def _json_without_times(path: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(path.read_text())
    for key in ("workers", "wall_s", "merged_from"):
        data["meta"].pop(key, None)
    for method in data["methods"]:
        method.pop("wall_s")
    for row in data["episodes"]:
        row.pop("wall_s")
    return data


def _md_without_times(path: Path) -> list[str]:
    return [line for line in path.read_text().splitlines() if not line.startswith("Wall time")]


@pytest.fixture
def runs(make_tiny_map: Callable[[int], Path], tmp_path: Path) -> tuple[Path, list[Path]]:
    map_path = make_tiny_map(2)
    evaluate(_config(map_path, tmp_path / "single", (3, 4, 5, 6)))
    parts = [tmp_path / "machine_a", tmp_path / "machine_b"]
    evaluate(_config(map_path, parts[0], (3, 4)))
    evaluate(_config(map_path, parts[1], (5, 6)))
    return tmp_path / "single", parts


def test_merged_runs_equal_the_single_run(runs: tuple[Path, list[Path]], tmp_path: Path) -> None:
    single, parts = runs
    out = tmp_path / "merged"
    assert main(["merge-results", *map(str, parts), "--out", str(out)]) == 0
    assert (out / "results.csv").read_text() == (single / "results.csv").read_text()
    assert _episodes(out / "episodes.csv") == _episodes(single / "episodes.csv")
    assert len(_episodes(out / "episodes.csv")) == 8  # 2 methods x 4 episodes
    assert _md_without_times(out / "results.md") == _md_without_times(single / "results.md")
    assert _json_without_times(out / "results.json") == _json_without_times(single / "results.json")
    merged_meta = json.loads((out / "results.json").read_text())["meta"]
    assert [m["seeds"] for m in merged_meta["merged_from"]] == [[3, 4], [5, 6]]
    for name in ("nll_over_time.png", "trajectories.png"):
        with Image.open(out / name) as a, Image.open(single / name) as b:
            assert np.array_equal(np.asarray(a), np.asarray(b)), name


def test_merge_refuses_overlapping_seeds_and_other_settings(
    runs: tuple[Path, list[Path]], make_tiny_map: Callable[[int], Path], tmp_path: Path
) -> None:
    single, parts = runs
    with pytest.raises(EvaluationInputError, match=r"seed 3 is in both"):
        merge_runs([single, parts[0]], tmp_path / "m1")
    other = tmp_path / "other"
    cfg = _config(make_tiny_map(2), other, (7,))
    evaluate(dataclasses.replace(cfg, max_steps=20))
    with pytest.raises(EvaluationInputError, match=r"max_steps=20"):
        merge_runs([parts[0], other], tmp_path / "m2")
    with pytest.raises(EvaluationInputError, match=r"no episodes.npz"):
        merge_runs([parts[0], tmp_path], tmp_path / "m3")
