from __future__ import annotations

import json

import pytest

from lerobot_matt.cli.main import main


def test_perf_env_prints_json(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["perf", "env", "--map", "procedural:1", "--steps", "20", "--repeats", "2", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["steps"] == 20 and out["repeats"] == 2 and len(out["steps_per_s_runs"]) == 2
    assert out["steps_per_s"] > 0 and out["peak_rss_mb"] > 0 and out["num_targets"] == 6
    assert 500 <= min(out["map_size_wh"]) and max(out["map_size_wh"]) <= 1300


def test_perf_env_rejects_a_missing_map(tmp_path) -> None:
    with pytest.raises(ValueError, match="does not exist"):
        main(["perf", "env", "--map", str(tmp_path / "nope.png"), "--steps", "5"])
