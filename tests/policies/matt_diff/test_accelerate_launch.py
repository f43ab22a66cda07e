"""Multi-process training: ``accelerate launch`` with 2 CPU processes runs ``lerobot-train`` on this plugin.

Each of the two training processes reports at exit (through a ``sitecustomize`` on ``PYTHONPATH``)
whether ``matt_diff`` was registered and the loader patch active in it; the checkpoint must be written
once, record 2 processes, load, and select actions. The launch runs once: a rank that stalls at exit
(the gloo teardown deadlock that ``lerobot_matt/compat/gloo_teardown.py`` prevents) fails the test after the
timeout, with every process's Python stacks in the output.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest
import torch

from lerobot_matt.policies.matt_diff.modeling_matt_diff import MattDiffPolicy

from ..conftest import build_expert_dataset, fixed_observation, tiny_cli_flags

BIN = Path(sys.executable).parent

PROBE = """
import atexit, faulthandler, os, signal, sys

# A stalled launch is diagnosable: on a timeout the test sends SIGUSR1 and each process writes every
# thread's Python stack to its stderr (the log) before it is killed.
faulthandler.register(signal.SIGUSR1, all_threads=True)

def _report():
    # Only the training processes (torchrun sets RANK): the launcher's argv names lerobot-train too, and
    # importing LeRobot there at exit cost 5-10 s of every run for nothing the test reads.
    if "lerobot-train" not in " ".join(sys.argv) or "RANK" not in os.environ:
        return
    from lerobot.configs.policies import PreTrainedConfig
    patch = sys.modules.get("lerobot_matt.compat.loader_patch")
    print(
        f"PROBE rank={os.environ.get('RANK')} known={'matt_diff' in PreTrainedConfig.get_known_choices()} "
        f"patch={bool(patch and patch.is_installed())}",
        flush=True,
    )

atexit.register(_report)
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _signal_tagged(token: str, signum: int) -> None:
    """Send ``signum`` to every process whose environment carries ``MATT_LAUNCH_TOKEN=token``: torch's
    elastic agent starts each worker in a session of its own, out of reach of the launcher's group."""
    tag = f"MATT_LAUNCH_TOKEN={token}".encode()
    for entry in Path("/proc").glob("[0-9]*"):
        try:
            if tag in (entry / "environ").read_bytes().split(b"\0"):
                os.kill(int(entry.name), signum)
        except (OSError, ProcessLookupError):
            continue  # gone meanwhile, or not ours to read


def _launch(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float) -> tuple[int, str]:
    """Run the launch once, in its own process group on a fresh rendezvous port, and return its exit
    code and output. On a timeout every process of the launch dumps its Python stacks into the output
    (SIGUSR1, see PROBE), is killed, and the test fails with that output: no retry, a stall is a bug.

    The output goes to a file, not a pipe: a pipe held open by a stalled worker would block the wait.
    """
    token = uuid.uuid4().hex
    log_path = cwd / "launch.log"
    port = ["--main_process_port", str(_free_port())]
    with log_path.open("w") as log:
        proc = subprocess.Popen(
            [cmd[0], cmd[1], *port, *cmd[2:]],
            cwd=cwd,
            env={**env, "MATT_LAUNCH_TOKEN": token},
            stdout=log,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            _signal_tagged(token, signal.SIGUSR1)
            time.sleep(5)  # faulthandler writes from a signal handler; give every process the time
            os.killpg(proc.pid, signal.SIGKILL)
            _signal_tagged(token, signal.SIGKILL)
            proc.wait()
            pytest.fail(
                f"accelerate launch timed out after {timeout} s; output, stacks at the end:\n"
                f"{log_path.read_text()[-20000:]}"
            )
    return proc.returncode, log_path.read_text()


@pytest.mark.slow
def test_accelerate_two_cpu_processes_train_save_once_and_load(tmp_path: Path) -> None:
    root = build_expert_dataset(tmp_path / "ds", "local/acc")
    (tmp_path / "probe").mkdir()
    (tmp_path / "probe" / "sitecustomize.py").write_text(PROBE)
    env = {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "OMP_NUM_THREADS": "1",
        "PYTHONPATH": str(tmp_path / "probe"),
        "HF_DATASETS_CACHE": str(tmp_path / "hf_cache"),
    }
    out = tmp_path / "train"
    # On a machine without GPUs, --multi_gpu is accelerate's torchrun launcher; Accelerate then runs
    # MULTI_CPU (gloo). `--cpu --num_processes 2` would start a single process (docs/scaling.md).
    cmd = [
        str(BIN / "accelerate"),
        "launch",
        "--multi_gpu",
        "--num_processes=2",
        "--num_machines=1",
        "--mixed_precision=no",
        "--dynamo_backend=no",
        str(BIN / "lerobot-train"),
        "--policy.type=matt_diff",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--dataset.repo_id=local/acc",
        f"--dataset.root={root}",
        "--steps=3",
        "--save_freq=3",
        "--batch_size=2",
        "--num_workers=0",
        "--log_freq=1",
        "--wandb.enable=false",
        *tiny_cli_flags("matt_diff"),
        f"--output_dir={out}",
    ]
    returncode, log = _launch(cmd, tmp_path, env, timeout=300)
    assert returncode == 0, log[-6000:]

    # The two processes' lines may interleave without a newline between them.
    probes = sorted(re.findall(r"PROBE rank=(\d) known=(True|False) patch=(True|False)", log))
    assert probes == [("0", "True", "True"), ("1", "True", "True")], log[-3000:]
    assert "Effective batch size: 2 x 2 = 4" in log
    assert log.count("Checkpoint policy after step 3") == 1  # only the main process saves
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == ["000003", "last"]
    state = out / "checkpoints" / "000003" / "training_state" / "training_step.json"
    assert json.loads(state.read_text())["step"] == 3

    policy = MattDiffPolicy.from_pretrained(out / "checkpoints" / "last" / "pretrained_model")
    policy.eval()
    policy.reset()
    with torch.no_grad():
        action = policy.select_action(fixed_observation())
    assert action.shape == (1, 2) and torch.isfinite(action).all()
