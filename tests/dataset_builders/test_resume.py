"""A real build process is interrupted (kill -9 of its whole process group, or Ctrl-C), then resumed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from lerobot_matt.dataset_builders.builder import build_dataset
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.journal import journaled_indices
from lerobot_matt.dataset_builders.provenance import read_jsonl
from lerobot_matt.dataset_builders.store import STATE_DIR, journal_dir

from .conftest import REPO_ID, assert_same_frames, load

pytestmark = pytest.mark.slow

EPISODES, STEPS, EVERY = 16, 40, 3


def _start(root: Path, tmp_path: Path) -> subprocess.Popen:
    cmd = [
        sys.executable, "-m", "lerobot_matt.cli.main", "build-dataset",
        "--repo-id", REPO_ID, "--root", str(root),
        "--maps", "procedural", "--episodes", str(EPISODES), "--max-steps", str(STEPS), "--workers", "2",
        "--seed", "11", "--checkpoint-every", str(EVERY), "--source", "synthetic", "--no-progress",
    ]  # fmt: skip
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_DATASETS_CACHE": str(tmp_path / "sub_cache")}
    return subprocess.Popen(
        cmd, env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )


def _state(root: Path) -> dict:
    path = root / STATE_DIR / "checkpoint" / "state.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {"committed_episodes": 0, "files": {}}


def _committed(root: Path) -> int:
    return int(_state(root)["committed_episodes"])


def _uncommitted_data_files(root: Path) -> list[str]:
    committed = _state(root)["files"]
    names = [p.relative_to(root).as_posix() for p in (root / "data").rglob("*.parquet")]
    return [n for n in names if n not in committed]


def _wait_mid_build(proc: subprocess.Popen, root: Path) -> None:
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(
                f"the build ended before it could be interrupted: {proc.stderr.read().decode()[-2000:]}"
            )
        # Kill while LeRobot has an open (footer-less) data file after a commit: the worst moment.
        if _committed(root) >= EVERY and _uncommitted_data_files(root):
            return
        time.sleep(0.05)
    pytest.fail("the build made no progress")


def _reference(make_config: Callable[..., BuildConfig]) -> BuildConfig:
    config = make_config("reference", episodes=EPISODES, max_steps=STEPS, seed=11, checkpoint_every=EVERY)
    build_dataset(config, progress=False)
    return config


@pytest.mark.slow
def test_kill9_mid_build_then_resume_equals_an_uninterrupted_build(
    tmp_path: Path, make_config: Callable[..., BuildConfig]
) -> None:
    root = tmp_path / "killed"
    proc = _start(root, tmp_path)
    try:
        _wait_mid_build(proc, root)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    committed = _committed(root)
    open_files = _uncommitted_data_files(root)
    finished = committed + len([i for i in journaled_indices(journal_dir(root)) if i >= committed])
    assert 0 < committed < EPISODES
    assert open_files  # a data file LeRobot had not finalised: the resume must roll it back
    # Usually finished > committed (the kill lands between commits); a commit racing the kill can prune.
    assert finished >= committed

    resumed = make_config("killed", episodes=EPISODES, max_steps=STEPS, seed=11, resume=True, workers=2)
    summary = build_dataset(resumed, progress=False)
    assert summary.replayed_episodes == finished - committed  # no finished episode was lost
    assert summary.new_episodes == EPISODES - committed

    ds = load(root)
    assert ds.meta.total_episodes == EPISODES and len(ds) == EPISODES * STEPS
    assert [r["episode_index"] for r in read_jsonl(root / "meta" / "matt_episodes.jsonl")] == list(
        range(EPISODES)
    )
    assert not (root / STATE_DIR).exists()
    assert_same_frames(root, _reference(make_config).root)


@pytest.mark.slow
def test_ctrl_c_keeps_every_written_episode_and_resumes(
    tmp_path: Path, make_config: Callable[..., BuildConfig]
) -> None:
    root = tmp_path / "interrupted"
    proc = _start(root, tmp_path)
    try:
        _wait_mid_build(proc, root)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err.decode()[-2000:]
    assert "--resume" in err.decode()
    saved = _committed(root)
    assert saved >= EVERY
    assert load(root).meta.total_episodes == saved  # the interrupted dataset loads as it is

    resumed = make_config("interrupted", episodes=EPISODES, max_steps=STEPS, seed=11, resume=True)
    build_dataset(resumed, progress=False)
    assert_same_frames(root, _reference(make_config).root)
