"""``lerobot-matt view`` and LeRobot's ``lerobot-dataset-viz`` on a tiny dataset, headless (.rrd files)."""

import os
import subprocess
import sys
from pathlib import Path

import datasets
import pytest

from lerobot_matt.cli.main import main

BIN = Path(sys.executable).parent
REPO_ID = "tester/view"


def require_viz() -> None:
    """Skip without the optional viz extra (rerun-sdk), except where ``MATT_REQUIRE_EXTRAS=1`` (CI
    installs the extra and sets it): there a missing extra fails the test instead of skipping it."""
    if os.environ.get("MATT_REQUIRE_EXTRAS") == "1":
        import rerun  # noqa: F401
    else:
        pytest.importorskip("rerun", reason="the viz extra is not installed")


@pytest.fixture
def env_dataset(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    from lerobot_matt.dataset_builders.builder import build_dataset
    from lerobot_matt.dataset_builders.config import BuildConfig

    monkeypatch.setattr(datasets.config, "HF_DATASETS_CACHE", tmp_path / "hf_datasets_cache")
    root = tmp_path / "ds"
    config = BuildConfig(
        repo_id=REPO_ID, root=root, maps=("procedural",), experts=("frontier",), episodes=2, max_steps=10
    )
    build_dataset(config, progress=False)
    return root


def _entity_paths(rrd: Path) -> set[str]:
    from rerun.experimental import RrdReader

    return {p.lstrip("/") for p in RrdReader(str(rrd)).store().schema().entity_paths()}


def test_view_writes_a_recording_and_a_figure(env_dataset: Path, tmp_path: Path) -> None:
    require_viz()
    from lerobot_matt.dataset_view.episode import load_episode
    from lerobot_matt.dataset_view.rerun_log import entity_paths

    rrd, png = tmp_path / "ep1.rrd", tmp_path / "ep1.png"
    argv = ["view", "--root", str(env_dataset), "--episode-index", "1", "--save", str(rrd), "--png", str(png)]
    assert main(argv) == 0
    view = load_episode(env_dataset, 1)
    assert view.true_targets is not None and view.free is not None
    expected = set(entity_paths(view))
    assert {"world/targets/true", "world/beliefs/ellipse_2sigma", "ego_map/visits"} <= expected
    assert expected <= _entity_paths(rrd)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_view_rejects_a_missing_episode(env_dataset: Path, tmp_path: Path) -> None:
    with pytest.raises(IndexError, match="episode_index 5 out of range"):
        main(["view", "--root", str(env_dataset), "--episode-index", "5", "--png", str(tmp_path / "x.png")])


@pytest.mark.slow
def test_lerobot_dataset_viz_saves_our_episode(env_dataset: Path, tmp_path: Path) -> None:
    require_viz()
    cmd = [str(BIN / "lerobot-dataset-viz"), "--repo-id", REPO_ID, "--root", str(env_dataset)]
    cmd += [
        "--episode-index",
        "0",
        "--save",
        "1",
        "--output-dir",
        str(tmp_path / "viz"),
        "--num-workers",
        "0",
    ]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rrd = tmp_path / "viz" / "tester_view_episode_0.rrd"
    # LeRobot logs the action, state, reward and done series; the ego map is no camera key: not shown.
    assert {"action", "state", "next.reward", "next.done"} <= _entity_paths(rrd)
