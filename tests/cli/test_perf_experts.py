import json

import pytest

from lerobot_matt.cli.main import main


@pytest.mark.slow  # imports every subcommand (torch, lerobot) and runs 3 short episodes
def test_perf_experts_json(capsys) -> None:
    rc = main(
        [
            "perf",
            "experts",
            "--map",
            "procedural:5",
            "--episodes",
            "1",
            "--steps",
            "60",
            "--backend",
            "world",
            "--json",
            "--quiet",
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["experts"]) == {"frontier", "uncertainty", "time"}
    for s in out["experts"].values():
        assert s["episodes"] == 1 and s["collisions"] == 0
        assert 0.0 < s["coverage_mean"] <= 1.0
        assert s["decision_ms_median"] > 0.0
        for key in ("rrt_ms_median", "rrt_ms_p95", "visible_80_mean", "redetections_20", "track_fraction"):
            assert key in s
    assert out["experts"]["frontier"]["track_fraction"] == 0.0
