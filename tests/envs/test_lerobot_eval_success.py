"""``pc_success`` and the per-episode metrics through LeRobot's own ``lerobot-eval`` (CPU, offline).

Two scripted policies (tests/envs/scripted_policies) in a small open room with one target under the
paper preset: one that turns in place, sees the whole room and never touches a wall (every episode
succeeds), and one that drives into the wall (every episode ends in a collision).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

BIN = Path(sys.executable).parent
POLICIES = Path(__file__).resolve().parent / "scripted_policies"
EPISODES = 2
LENGTH = 30


def _room(path: Path) -> Path:
    grey = np.zeros((120, 150), dtype=np.uint8)  # diagonal 192 px < the 200 px FoV range
    grey[6:-6, 6:-6] = 255
    Image.fromarray(grey).save(path)
    return path


def _lerobot_eval(behaviour: str, room: Path, out: Path) -> tuple[dict, list[dict]]:
    env = {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "OMP_NUM_THREADS": "1",
        "MPLBACKEND": "Agg",
        "PYTHONPATH": os.pathsep.join(p for p in (str(POLICIES), os.environ.get("PYTHONPATH", "")) if p),
    }
    log = out / "episode_metrics.jsonl"
    cmd = [
        str(BIN / "lerobot-eval"),
        "--policy.discover_packages_path=matt_scripted_policy",
        "--policy.type=matt_scripted",
        f"--policy.behaviour={behaviour}",
        "--policy.device=cpu",
        "--env.type=matt_tracking",
        f"--env.env_kwargs={json.dumps({'map': str(room), 'num_targets': 1})}",
        f"--env.episode_length={LENGTH}",
        "--env.video_size=64",
        f"--env.episode_metrics_path={log}",
        f"--eval.n_episodes={EPISODES}",
        f"--eval.batch_size={EPISODES}",
        "--eval.use_async_envs=false",
        f"--output_dir={out}",
    ]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"lerobot-eval failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"
    info = json.loads((out / "eval_info.json").read_text())
    return info, [json.loads(line) for line in log.read_text().splitlines()]


@pytest.mark.slow
def test_pc_success_separates_a_sure_success_from_a_sure_failure(tmp_path: Path) -> None:
    room = _room(tmp_path / "room.png")
    info, episodes = _lerobot_eval("circle", room, tmp_path / "circle")
    assert info["overall"]["pc_success"] == 100.0 and info["overall"]["n_episodes"] == EPISODES
    assert [e["seed"] for e in episodes] == [1000, 1001]  # LeRobot's default --seed + the episode index
    for e in episodes:
        assert e["is_success"] and e["targets_detected"] == e["n_targets"] == 1
        assert e["steps"] == LENGTH and not e["collision_terminated"] and not e["collision_freeze"]
        values = [e["nll_per_step"], e["entropy_per_step"], e["rmse_per_step_px"]]
        assert e["rmse_per_step_px"] is not None and np.isfinite(values).all()
        assert 0.0 < e["explored_fraction"] <= 1.0

    info, episodes = _lerobot_eval("wall", room, tmp_path / "wall")
    assert info["overall"]["pc_success"] == 0.0 and info["overall"]["n_episodes"] == EPISODES
    assert len(episodes) == EPISODES
    for e in episodes:
        assert not e["is_success"] and e["collision_terminated"] and e["steps"] < LENGTH
    # LeRobot 0.6.1 keeps its own schema: the per-episode metrics are only in the JSONL file.
    assert "nll_per_step" not in json.dumps(info)
