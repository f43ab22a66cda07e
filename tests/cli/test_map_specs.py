"""One map-spec grammar in every command that takes a map (issue: build-dataset refused procedural:7)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import pytest

from lerobot_matt._registration import GYM_ID, register_gym
from lerobot_matt.cli.main import build_parser, main

SPECS = ("procedural:7", "procedural-tight", "procedural-tight:3", "procedural-maze:2", "procedural-roomy")

# (argv before the map, the map option, argv after, the parsed attribute)
COMMANDS = {
    "build-dataset": (
        ["build-dataset", "--repo-id", "u/n", "--root", "r", "--episodes", "1"],
        "--maps",
        "maps",
    ),
    "evaluate": (["evaluate", "--methods", "stationary"], "--map", "map"),
    "perf experts": (["perf", "experts"], "--map", "map"),
    "perf env": (["perf", "env"], "--map", "map"),
    "perf build": (["perf", "build"], "--maps", "maps"),
    "train-dqn": (["train-dqn", "--timesteps", "1", "--out", "o"], "--map", "maps"),
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("spec", SPECS)
def test_every_cli_accepts_every_spec(command: str, spec: str) -> None:
    argv, option, attr = COMMANDS[command]
    args = build_parser().parse_args([*argv, option, spec])
    value = getattr(args, attr)
    assert value == spec or value == [spec]


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_cli_rejects_a_bad_spec_naming_the_grammar(
    command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    argv, option, _ = COMMANDS[command]
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args([*argv, option, "procedural:seven"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "procedural:seven" in err and "procedural-tight[:SEED]" in err and "Traceback" not in err


@pytest.mark.parametrize("spec", ["procedural-tight:3", "procedural-maze"])
def test_gym_make_accepts_the_specs(spec: str) -> None:
    register_gym()
    env = gym.make(GYM_ID, map=spec, disable_env_checker=True)
    env.reset(seed=1)
    name = env.unwrapped.occupancy.name  # type: ignore[attr-defined]
    assert name.startswith(spec.split(":")[0] + ":")
    env.close()


def test_perf_experts_runs_on_a_tight_plan(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["perf", "experts", "--map", "procedural-tight:3", "--episodes", "1", "--steps", "20"]
    assert main([*argv, "--experts", "frontier", "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["per_map"]["procedural-tight:3"]["frontier"]["episodes"] == 1


def test_evaluate_runs_on_a_tight_plan(tmp_path: Path) -> None:
    argv = ["evaluate", "--map", "procedural-tight:3", "--methods", "stationary", "--episodes", "1"]
    assert main([*argv, "--max-steps", "5", "--out", str(tmp_path / "ev")]) == 0


def test_evaluate_refuses_a_plan_per_episode(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    argv = ["evaluate", "--map", "procedural-tight", "--methods", "stationary", "--episodes", "1"]
    assert main([*argv, "--max-steps", "5", "--out", str(tmp_path / "ev")]) == 2
    assert "procedural-tight:SEED" in capsys.readouterr().err


def test_floorplans_writes_grey_level_pngs_that_load_back(tmp_path: Path, capsys) -> None:
    import numpy as np

    from lerobot_matt.envs.world import load_map

    assert main(["floorplans", "procedural-tight:3", "procedural-maze:1", "--out", str(tmp_path)]) == 0
    for spec in ("procedural-tight:3", "procedural-maze:1"):
        png = tmp_path / f"{spec.replace(':', '_')}.png"
        np.testing.assert_array_equal(load_map(str(png)).free, load_map(spec).free)
    assert "procedural-maze_1.png" in capsys.readouterr().out
    assert main(["floorplans", "procedural-tight", "--out", str(tmp_path)]) == 2  # needs a seed
