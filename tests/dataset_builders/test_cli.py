from pathlib import Path

import pytest

from lerobot_matt.cli.main import main

from .conftest import REPO_ID, load


def _args(root: Path, *extra: str) -> list[str]:
    base = ["build-dataset", "--repo-id", REPO_ID, "--root", str(root), "--maps", "procedural"]
    base += ["--episodes", "3", "--max-steps", "5", "--source", "synthetic", "--no-progress"]
    return base + list(extra)


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--experts", "frontier,wizard"], "experts"),
        (["--episodes", "0"], "episodes"),
        (["--maps", "/no/such/map.png"], "/no/such/map.png"),
        (["--workers", "0"], "workers"),
    ],
)
def test_invalid_arguments_fail_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], needle: str
) -> None:
    root = tmp_path / "never"
    assert main(_args(root, *extra)) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert not root.exists()


def test_build_prints_a_summary_and_refuses_a_second_build(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = tmp_path / "cli"
    assert main(_args(root)) == 0
    out = capsys.readouterr().out
    assert "episodes 3" in out and "KB/frame" in out and "frontier" in out
    assert load(root).meta.total_episodes == 3
    assert main(_args(root)) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(_args(root, "--resume")) == 0


def test_push_offline_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(_args(tmp_path / "p", "--push-to-hub")) == 1
    err = capsys.readouterr().err
    assert "not reachable" in err and "Traceback" not in err
