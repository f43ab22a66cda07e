"""The docs' command blocks run as written, at small size, so that they cannot drift from the code.

Every ``bash`` block of README.md and docs/*.md is read from its file at test time and run through bash
(``docs_shell.py``) with the sizes of its entry in ``docs_command_table.py``; the project's programs
run in this process (``docs_programs.py``), the Hub is a local folder (``docs_hub.py``). Lines that
cannot run here are still checked against the program's own parser; the table says why for each.
``docs/scaling.md``'s sharded recipe also runs machine by machine (``test_scaling_recipe_...``).
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
from collections.abc import Iterator
from pathlib import Path

import datasets
import pytest
from filelock import FileLock

from lerobot_matt.dataset_builders.builder import build_dataset
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.provenance import BUILD_META

from .dataset_builders.conftest import assert_same_frames, load
from .docs_blocks import command_blocks, untagged_command_lines
from .docs_command_table import BC, DIFF, TABLE
from .docs_hub import LocalHub
from .docs_programs import run_call
from .docs_runner import MAPS, BlockCalls, Entry, expand_ellipsis, prepare_folder, substitute
from .docs_shell import Call, run_bash

BLOCKS = {block.key: block for block in command_blocks()}
SCALING = "docs/scaling.md > Recipe: N machines, the Hub as meeting point"


def test_every_command_block_has_an_entry() -> None:
    missing = sorted(set(BLOCKS) - set(TABLE))
    stale = sorted(set(TABLE) - set(BLOCKS))
    assert not missing, f"command blocks without an entry in tests/docs_command_table.py: {missing}"
    assert not stale, f"entries of tests/docs_command_table.py that match no block: {stale}"


def test_untagged_blocks_hold_no_commands() -> None:
    assert not untagged_command_lines(), "tag these blocks ```bash so that they are checked"


def test_ellipsis_stands_for_the_earlier_command() -> None:
    first = ("evaluate", "--map", "m.png", "--seeds", "1-2", "--out", "a", "--methods", "x,y")
    later = Call("lerobot-matt", ("evaluate", "...", "--out", "b", "--protocol", "paper"), Path())
    assert expand_ellipsis(later, {("lerobot-matt", "evaluate"): first}).args == (
        "evaluate", "--map", "m.png", "--seeds", "1-2", "--out", "b", "--methods", "x,y",
        "--protocol", "paper",
    )  # fmt: skip
    with pytest.raises(AssertionError, match=r"no earlier `lerobot-matt evaluate`"):
        expand_ellipsis(later, {})
    assert (
        substitute("a --episodes 20 /tmp/x", (("--episodes 20", "--episodes 1"),)) == "a --episodes 1 tmp/x"
    )
    with pytest.raises(AssertionError, match="no longer matches"):
        substitute("a", (("--episodes 20", "--episodes 1"),))


# ── shared fixtures: built once per run (across xdist workers) and copied into each block's folder ──


class DocsFixtures:
    """Small builds the blocks read (a dataset, checkpoints, an evaluation), made on first use."""

    def __init__(self, root: Path) -> None:
        self.root = root

    def get(self, name: str) -> Path:
        target = self.root / name
        with FileLock(str(self.root / f"{name}.lock")):
            if not (self.root / f"{name}.done").is_file():
                shutil.rmtree(target, ignore_errors=True)
                self._build(name, target)
                (self.root / f"{name}.done").touch()
        return target / "checkpoints" / "last" / "pretrained_model" if name.startswith("matt_") else target

    def _build(self, name: str, target: Path) -> None:
        if name == "dataset":
            config = BuildConfig(
                repo_id="local/matt_expert",
                root=target,
                maps=("procedural",),
                episodes=4,  # a 0.67 / 0.33 split (docs/dataset_tools.md) keeps an episode in each part
                max_steps=24,
                env_kwargs={"preset": "reference", "collision_mode": "block"},
            )
            build_dataset(config, progress=False)
            return
        dataset = self.get("dataset")
        data = ["--dataset.repo_id=local/matt_expert", f"--dataset.root={dataset}", f"--output_dir={target}"]
        lines = {
            "matt_diff": ("lerobot-train", "--policy.type=matt_diff", *shlex.split(DIFF), *data),
            "matt_diff_nomap": (
                "lerobot-train",
                "--policy.type=matt_diff",
                "--policy.use_map_encoder=false",
                "--policy.safe_sampling=false",
                "--policy.clearance_input=false",
                *shlex.split(DIFF),
                *data,
            ),
            "matt_bc": ("lerobot-train", "--policy.type=matt_bc", *shlex.split(BC), *data),
            "dqn": (
                "lerobot-matt", "train-dqn", "--map", "procedural:0", "--timesteps", "16",
                "--out", str(target),
            ),
            "eval_run": (
                "lerobot-matt", "evaluate", "--map", "procedural-tight:900101", "--seeds", "57-57",
                "--max-steps", "4", "--methods", "frontier,stationary", "--out", str(target), "--no-progress",
            ),
        }  # fmt: skip
        program, *args = lines[name]
        if program == "lerobot-train":
            args += ["--policy.device=cpu", "--policy.push_to_hub=false"]
        assert run_call(Call(program, tuple(args), self.root)) == 0, name


@pytest.fixture(scope="session")
def docs_fixtures(tmp_path_factory: pytest.TempPathFactory) -> DocsFixtures:
    base = tmp_path_factory.getbasetemp()
    # xdist workers share their parent folder: the first worker that needs a fixture builds it.
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    root = shared / "docs_fixtures"
    root.mkdir(exist_ok=True)
    return DocsFixtures(root)


@pytest.fixture
def block_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[LocalHub]:
    """Caches in tmp_path, the Hub as a local folder."""
    monkeypatch.setattr(datasets.config, "HF_DATASETS_CACHE", tmp_path / "hf_datasets_cache")
    monkeypatch.setenv("HF_LEROBOT_HOME", str(tmp_path / "hf_lerobot_home"))
    hub = LocalHub(tmp_path / "hub")
    hub.install(monkeypatch)
    yield hub


def _fixture_names(entry: Entry) -> set[str]:
    return {name for _, name in entry.fixtures} | {v[1:] for _, v in entry.env if v.startswith("@")}


def _report(calls: BlockCalls, output: str) -> str:
    lines = "\n".join(f"  [{how}] {line}" for line, how in calls.lines)
    return f"lines:\n{lines}\noutput (last 6000 characters):\n{output[-6000:]}"


@pytest.mark.slow
@pytest.mark.parametrize("key", sorted(TABLE))
def test_block_runs_as_documented(
    key: str, tmp_path: Path, docs_fixtures: DocsFixtures, block_env: LocalHub
) -> None:
    entry = TABLE[key]
    script = substitute(BLOCKS[key].text, entry.subs)
    if ("$MAPS" in script or "shared/maps" in script) and not MAPS.is_dir():
        # As every other test that reads the paper's floor plans: they are not part of the repository.
        pytest.skip(f"the paper maps are not available at {MAPS}")
    folder = tmp_path / "block"
    env = prepare_folder(folder, entry, {name: docs_fixtures.get(name) for name in _fixture_names(entry)})
    calls = BlockCalls(entry)
    done = run_bash(script, folder, calls, env)
    assert done.returncode == 0 and not done.errors, _report(calls, done.output)
    assert calls.lines, f"{key}: bash ran none of the block's commands"
    assert not calls.unmatched_parse_patterns(), f"parse patterns that match no line: {_report(calls, '')}"
    if entry.run:
        assert any(how == "run" for _, how in calls.lines), f"{key}: nothing ran; mark the entry run=False"
    missing = [rel for rel in entry.expect if not (folder / rel).exists()]
    assert not missing, f"{key}: the block did not write {missing}\n{_report(calls, done.output)}"


# ── docs/scaling.md section 1, machine by machine ──────────────────────────────────────────────


def recipe_parts(text: str) -> list[str]:
    """The recipe's parts, each starting at a comment that says where it runs ("# on ...", "# or ...")."""
    parts = re.split(r"(?m)^(?=# (?:on|or) )", text)
    return [p for p in parts if p.strip()]


USER = ("USER/", "tester/")
SIZES = (
    ("--episodes 300 --max-steps 1000", "--episodes 3 --max-steps 16"),
    ("--workers 2", "--workers 1"),
    USER,
)


def _run_part(text: str, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    calls = BlockCalls(Entry())
    done = run_bash(text, folder, calls)
    assert done.returncode == 0 and not done.errors, _report(calls, done.output)
    assert all(how == "run" for _, how in calls.lines) and calls.lines, _report(calls, done.output)


@pytest.mark.slow
def test_scaling_recipe_as_documented(tmp_path: Path, block_env: LocalHub) -> None:
    """Two machines build and push a shard each under their own repo id; a third downloads, merges and
    pushes; a fourth merges copied folders. Both merges equal one unsharded build."""
    machine, merge_from_hub, merge_folders = recipe_parts(BLOCKS[SCALING].text)
    assert machine.startswith("# on machine I") and "N=4; I=0" in machine
    for i in range(2):
        _run_part(substitute(machine, (("N=4; I=0", f"N=2; I={i}"), *SIZES)), tmp_path / f"machine{i}")
    # "(interrupted? the same command with --resume, then it pushes)": on a complete shard it only pushes.
    again = substitute(
        machine, (("N=4; I=0", "N=2; I=0"), ("--push-to-hub", "--resume --push-to-hub"), *SIZES)
    )
    _run_part(again, tmp_path / "machine0")
    shards = [f"tester/matt_experts-shard{i}" for i in range(2)]
    assert block_env.calls.count(("upload_folder", shards[0])) == 2
    assert all((block_env.repo(r) / BUILD_META).is_file() for r in shards)

    two_shards = (" USER/matt_experts-shard2 USER/matt_experts-shard3", "")
    _run_part(substitute(merge_from_hub, (two_shards, USER)), tmp_path / "merger")
    merged = tmp_path / "merger" / "data" / "matt_experts"
    meta = json.loads((merged / BUILD_META).read_text())
    assert meta["episodes"] == 3 and load(merged).meta.total_episodes == 3
    assert [s["repo_id"] for s in meta["merged"]["shards"]] == shards
    assert (block_env.repo("tester/matt_experts") / BUILD_META).is_file()  # the merged set was pushed

    copier = tmp_path / "copier"
    for i in range(2):  # "from folders copied by other means"
        shutil.copytree(tmp_path / f"machine{i}" / "data" / f"shard{i}", copier / "data" / f"shard{i}")
    _run_part(substitute(merge_folders, (USER,)), copier)
    assert_same_frames(copier / "data" / "matt_experts", merged)

    unsharded = BuildConfig(
        repo_id="tester/matt_experts",
        root=tmp_path / "unsharded",
        maps=("procedural",),
        episodes=3,
        max_steps=16,
        seed=0,
    )
    build_dataset(unsharded, progress=False)
    assert_same_frames(merged, unsharded.root)
    assert meta["recipe"] == json.loads((unsharded.root / BUILD_META).read_text())["recipe"]
