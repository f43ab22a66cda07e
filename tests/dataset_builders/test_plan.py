from collections import Counter
from pathlib import Path

from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.plan import make_plan


def test_plan_is_deterministic_balanced_and_seeded(tmp_path: Path) -> None:
    maps = []
    for name in ("a.png", "b.png"):
        (tmp_path / name).write_bytes(b"")
        maps.append(str(tmp_path / name))
    config = BuildConfig(repo_id="u/n", root=tmp_path / "r", maps=tuple(maps), episodes=12, seed=3)
    plan = make_plan(config)
    assert plan == make_plan(config)
    assert [s.index for s in plan] == list(range(12))
    assert Counter((s.expert, s.map_spec) for s in plan) == {(e, m): 2 for e in config.experts for m in maps}
    assert len({s.episode_seed for s in plan}) == 12
    assert all(s.map_seed is None for s in plan)
    other = make_plan(BuildConfig(repo_id="u/n", root=tmp_path / "r", maps=tuple(maps), episodes=12, seed=4))
    assert [s.episode_seed for s in other] != [s.episode_seed for s in plan]


def test_longer_plan_extends_shorter_one(tmp_path: Path) -> None:
    short = make_plan(BuildConfig(repo_id="u/n", root=tmp_path, maps=("procedural",), episodes=3, seed=1))
    long = make_plan(BuildConfig(repo_id="u/n", root=tmp_path, maps=("procedural",), episodes=9, seed=1))
    assert long[:3] == short
    assert all(s.map_seed is not None for s in long)
    assert [s.task for s in long[:3]] == [
        "frontier exploration",
        "uncertainty-based hybrid",
        "time-based hybrid",
    ]


def test_procedural_builds_mix_tight_and_roomy_plans(tmp_path: Path) -> None:
    from lerobot_matt.envs.world import load_map

    plan = make_plan(BuildConfig(repo_id="u/n", root=tmp_path, maps=("procedural",), episodes=24, seed=0))
    # The rollout loads procedural:<map seed>; the mixed family makes it tight or roomy.
    sides = [max(load_map(f"procedural:{s.map_seed}").free.shape) for s in plan]
    tight = sum(side <= 600 for side in sides)
    assert 6 <= tight <= 18, sides


def test_fixed_and_per_episode_family_specs_in_a_plan(tmp_path: Path) -> None:
    maps = ("procedural-tight:7", "procedural-maze")
    plan = make_plan(BuildConfig(repo_id="u/n", root=tmp_path, maps=maps, episodes=6, seed=0))
    assert Counter(s.map_spec for s in plan) == {m: 3 for m in maps}
    # Only bare 'procedural' gets a plan seed from the build; other families draw theirs in the env.
    assert all(s.map_seed is None for s in plan)
