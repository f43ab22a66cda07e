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


def test_perf_experts_counts_fallbacks_per_kind(capsys, caplog) -> None:
    argv = ["perf", "experts", "--map", "procedural-maze:3", "--episodes", "1", "--steps", "80"]
    argv += ["--experts", "frontier", "--backend", "world", "--json", "--quiet"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["experts"]) == {"frontier"}
    total: dict[str, int] = {}
    for s in out["experts"].values():
        assert s["episodes"] == 1 and s["collisions"] == 0
        assert s["fallbacks"] == sum(s["fallback_counts"].values())
        for kind, n in s["fallback_counts"].items():
            total[kind] = total.get(kind, 0) + n
        assert "search_cpu_ms_median" in s and "fallbacks_per_100_decisions" in s
    assert out["fallback_counts"] == dict(sorted(total.items()))
    assert out["experts"]["frontier"]["searches"] > 0  # the grid planner searches
    # No fallback reaches the console at WARNING except the one abnormal-rate line per run.
    warnings = [r for r in caplog.records if r.levelname == "WARNING" and "fallback" in r.getMessage()]
    assert len(warnings) <= 1
    if warnings:
        assert "procedural-maze:3 seed 57" in warnings[0].getMessage()
