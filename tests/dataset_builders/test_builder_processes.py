"""How the builder starts its workers: from Python's fork server, never by forking the (threaded) writer;
a worker that dies fails the build instead of leaving it waiting."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from collections.abc import Callable
from multiprocessing import forkserver
from pathlib import Path

import pytest

from lerobot_matt.dataset_builders.builder import WORKER_MODULES, build_dataset
from lerobot_matt.dataset_builders.config import BuildConfig

_FORKS: list[int] = []
_COUNTING = [False]


def _count_fork() -> None:
    if _COUNTING[0]:
        _FORKS.append(os.getpid())


os.register_at_fork(before=_count_fork)  # once per test process; counts only while _COUNTING is set


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forkserver is the Linux start method")
def test_the_writer_never_forks_and_the_workers_come_from_the_preloaded_fork_server(
    make_config: Callable[..., BuildConfig],
) -> None:
    _FORKS.clear()
    _COUNTING[0] = True
    try:
        summary = build_dataset(make_config("ds", episodes=4, workers=2), progress=False)
    finally:
        _COUNTING[0] = False
    assert summary.episodes == 4
    assert _FORKS == []  # os.fork() in this (multi-threaded) process: never
    assert summary.worker_cpu_seconds > 0  # measured in the workers, which are not our children
    server = forkserver._forkserver._forkserver_pid  # type: ignore[attr-defined]
    assert server is not None and server != os.getpid()
    cmdline = Path(f"/proc/{server}/cmdline").read_bytes().decode()
    assert all(module in cmdline for module in WORKER_MODULES), cmdline


@pytest.mark.slow
def test_a_script_without_the_main_guard_fails_at_once_instead_of_hanging(tmp_path: Path) -> None:
    script = tmp_path / "unguarded.py"
    script.write_text(
        textwrap.dedent(
            f"""
            from pathlib import Path
            from lerobot_matt.dataset_builders.builder import build_dataset
            from lerobot_matt.dataset_builders.config import BuildConfig

            build_dataset(BuildConfig(repo_id="local/x", root=Path({str(tmp_path / "ds")!r}),
                          maps=("procedural",), episodes=2, max_steps=8, source="synthetic"), progress=False)
            """
        )
    )
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
    # Under multiprocessing.Pool this waited forever (a worker that dies at start is replaced, and its
    # episode never arrives); the timeout is the failure mode of that bug, not a number to meet.
    proc = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode != 0
    assert "BrokenProcessPool: a build worker process died" in proc.stderr, proc.stderr[-3000:]
    assert 'if __name__ == "__main__":' in proc.stderr
