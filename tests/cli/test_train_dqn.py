import json
from pathlib import Path

import numpy as np
import pytest

from lerobot_matt.baselines.dqn_checkpoint import load_dqn_policy
from lerobot_matt.cli.main import build_parser, main


def test_train_dqn_cli_writes_a_loadable_checkpoint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "dqn"
    argv = [
        "train-dqn",
        "--map",
        "procedural:3",
        "--timesteps",
        "80",
        "--out",
        str(out),
        "--seed",
        "3",
        "--buffer-size",
        "200",
        "--learning-starts",
        "40",
        "--batch-size",
        "8",
        "--no-progress",
    ]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["checkpoint"] == str(out) and summary["timesteps"] >= 80 and summary["env_steps_per_s"] > 0
    policy = load_dqn_policy(out)
    assert policy.checkpoint.config.seed == 3 and policy.checkpoint.config.maps == ("procedural:3",)
    obs = {
        "agent_pos": np.array([50.0, 50.0, 0.0], np.float32),
        "targets": np.zeros((6, 5), np.float32),
        "target_mask": np.zeros(6, np.float32),
        "ego_map": np.zeros((4, 128, 128), np.float32),
    }
    assert policy.act(obs).shape == (2,)


def test_train_dqn_cli_rejects_bad_arguments() -> None:
    parser = build_parser()
    with pytest.raises(SystemExit):
        parser.parse_args(["train-dqn", "--timesteps", "10", "--out", "x"])  # --map is required
    args = parser.parse_args(["train-dqn", "--map", "procedural", "--timesteps", "0", "--out", "x"])
    with pytest.raises(ValueError, match=r"DqnConfig\.timesteps"):
        args.func(args)


@pytest.mark.slow
def test_sigterm_saves_a_partial_checkpoint(tmp_path: Path) -> None:
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "dqn"
    log = tmp_path / "stderr.txt"
    cmd = [sys.executable, "-m", "lerobot_matt.cli.main", "train-dqn", "--map", "procedural:3"]
    cmd += ["--timesteps", "100000", "--out", str(out), "--buffer-size", "300", "--learning-starts", "50"]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
    with log.open("w") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, env=env)
        deadline = time.monotonic() + 120
        while "train-dqn:" not in log.read_text() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=120)
    assert proc.returncode == 130
    assert "Traceback" not in log.read_text() and "partial checkpoint saved" in log.read_text()
    meta = json.loads((out / "dqn_checkpoint.json").read_text())
    assert meta["training"]["interrupted"] is True and 0 < meta["training"]["timesteps_done"] < 100000
    assert load_dqn_policy(out).checkpoint.training["interrupted"] is True
