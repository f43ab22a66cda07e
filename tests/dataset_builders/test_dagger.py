"""DAgger builds: the shipped policy drives, every label is the expert's action at the reached state."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.dagger import DaggerConfig, PolicyDriver, model_digest
from lerobot_matt.dataset_builders.provenance import BUILD_META, EPISODES_META, read_jsonl

from .conftest import assert_same_frames, load, replay_first_episode

SHIPPED = Path(__file__).resolve().parents[2] / "pretrained" / "matt_diff_cpu"
BLOCK = {"preset": "reference", "collision_mode": "block"}
STEPS = 20


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"policy": str(SHIPPED), "expert_mix": 1.0}, "expert_mix"),
        ({"policy": str(SHIPPED), "expert_mix": -0.1}, "expert_mix"),
        ({"expert_mix": 0.5}, "needs DaggerConfig.policy"),
        ({"policy": "/nonexistent/checkpoint"}, "DaggerConfig.policy"),
        ({"policy": ""}, "DaggerConfig.policy"),
    ],
)
def test_bad_settings_name_the_field(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(ValueError, match=field):
        DaggerConfig(**kwargs)  # type: ignore[arg-type]


def test_dagger_needs_block_collisions(make_config: Callable[..., BuildConfig]) -> None:
    with pytest.raises(ValueError, match="dagger needs env_kwargs collision_mode='block'"):
        make_config(source="env", dagger=DaggerConfig(policy=str(SHIPPED)))


@pytest.mark.closed_loop
def test_policy_drives_and_the_expert_labels(make_config: Callable[..., BuildConfig]) -> None:
    from lerobot_matt.dataset_builders.builder import build_dataset

    dagger = DaggerConfig(policy=str(SHIPPED), expert_mix=0.3)
    config = make_config(
        "dagger",
        source="env",
        episodes=2,
        max_steps=STEPS,
        experts=("frontier",),
        env_kwargs=BLOCK,
        dagger=dagger,
    )
    build_dataset(config, progress=False)
    ds = load(config.root)
    rows = read_jsonl(config.root / EPISODES_META)
    assert all(r["dagger"]["policy_sha256"] == model_digest(SHIPPED) for r in rows)
    # Replay episode 0 with its own driver: the stored states are those the mixed driver reached, and
    # each stored action is what the expert says there.
    row = rows[0]
    driver = PolicyDriver(dagger)
    driver.reset(row["episode_seed"])
    differs = 0

    def execute(t: int, obs: dict[str, np.ndarray], env: gym.Env, label: np.ndarray) -> np.ndarray:
        nonlocal differs
        executed = driver.act(obs, env, label)
        differs += int(not np.array_equal(executed, label))
        return executed

    replay_first_episode(ds, row, execute)
    assert driver.policy_steps == row["dagger"]["policy_steps"]
    # expert_mix 0.3: most steps are the policy's, and its actions are not the expert's.
    assert STEPS // 2 <= row["dagger"]["policy_steps"] < STEPS
    assert differs == row["dagger"]["policy_steps"]
    assert BuildConfig.from_dict(config.to_dict()).dagger == dagger
    totals = json.loads((config.root / BUILD_META).read_text(encoding="utf-8"))["totals"]
    assert totals["dagger_episodes"] == 2
    assert totals["policy_steps"] == sum(r["dagger"]["policy_steps"] for r in rows)
    card = (config.root / "README.md").read_text(encoding="utf-8")
    assert "**DAgger**" in card and "probability 0.3" in card


@pytest.mark.closed_loop
def test_dagger_build_is_deterministic(make_config: Callable[..., BuildConfig]) -> None:
    from lerobot_matt.dataset_builders.builder import build_dataset

    dagger = DaggerConfig(policy=str(SHIPPED), expert_mix=0.5)
    kwargs = {"source": "env", "episodes": 1, "max_steps": 12, "env_kwargs": BLOCK, "dagger": dagger}
    a, b = make_config("a", **kwargs), make_config("b", **kwargs)
    build_dataset(a, progress=False)
    build_dataset(b, progress=False)
    assert_same_frames(a.root, b.root)


def test_rebuild_command_reproduces_the_recipe(
    make_config: Callable[..., BuildConfig], tmp_path: Path
) -> None:
    import shlex

    from lerobot_matt.cli.build_dataset import config_from_args
    from lerobot_matt.cli.main import build_parser
    from lerobot_matt.dataset_builders.perturbation import RECOVERY
    from lerobot_matt.dataset_builders.provenance import rebuild_command

    config = make_config(
        "r",
        source="env",
        env_kwargs=BLOCK,
        perturbation=RECOVERY,
        dagger=DaggerConfig(policy=str(SHIPPED), expert_mix=0.25),
    )
    argv = shlex.split(rebuild_command(config).replace("--root PATH", f"--root {tmp_path / 'again'}"))
    assert argv[:2] == ["lerobot-matt", "build-dataset"]
    again = config_from_args(build_parser().parse_args(argv[1:]))
    assert again.recipe() == config.recipe()
