"""``--shard I/N``: parsing, the disjoint cover of the plan, and the same seeds as an unsharded build."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from lerobot_matt.cli.main import main
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.plan import make_plan
from lerobot_matt.dataset_builders.provenance import rebuild_command
from lerobot_matt.dataset_builders.shard import Shard


@pytest.mark.parametrize("text", ["3/2", "2/2", "-1/2", "0/0", "a/2", "1", "1/2/3"])
def test_bad_shard_text_names_the_flag_and_value(text: str) -> None:
    with pytest.raises(ValueError, match=rf"--shard '{text}'"):
        Shard.parse(text)


def test_cli_rejects_shard_3_of_2_before_building(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["build-dataset", "--repo-id", "u/x", "--root", str(tmp_path / "ds"), "--maps", "procedural"]
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--episodes", "4", "--shard", "3/2"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--shard '3/2'" in err and "0 <= index < count (2)" in err
    assert not (tmp_path / "ds").exists()


@pytest.mark.parametrize(("episodes", "count"), [(10, 3), (7, 7), (5, 2), (100, 8)])
def test_shards_cover_the_plan_once_in_order(episodes: int, count: int) -> None:
    ranges = [Shard(i, count).episode_range(episodes) for i in range(count)]
    assert [i for r in ranges for i in r] == list(range(episodes))
    assert all(len(r) >= 1 for r in ranges)
    assert max(map(len, ranges)) - min(map(len, ranges)) <= 1  # balanced


def test_shard_plans_equal_the_unsharded_plan(make_config: Callable[..., BuildConfig]) -> None:
    full = make_plan(make_config(episodes=11, maps=("procedural", "procedural-tight")))
    parts = [
        make_plan(make_config(episodes=11, maps=("procedural", "procedural-tight"), shard=f"{i}/3"))
        for i in range(3)
    ]
    assert [spec for part in parts for spec in part] == full  # same index, expert, map, seeds


def test_shard_is_part_of_the_recipe_and_the_rebuild_command(make_config: Callable[..., BuildConfig]) -> None:
    config = make_config(episodes=6, shard=" 1 / 2 ")
    assert config.shard == "1/2"
    assert config.recipe()["shard"] == "1/2" and make_config(episodes=6).recipe()["shard"] is None
    assert "--shard 1/2" in rebuild_command(config)
    assert BuildConfig.from_dict(config.to_dict()) == config


def test_more_shards_than_episodes_is_refused(make_config: Callable[..., BuildConfig]) -> None:
    with pytest.raises(ValueError, match=r"BuildConfig.shard '0/5': 5 shards need at least 5 episodes"):
        make_config(episodes=4, shard="0/5")
