"""Env steps/s and build frames/s of two source trees of this project, interleaved in one run.

    python docs/compare_trees.py OLD_TREE NEW_TREE [--runs 7]

Each tree is a plain checkout (``git archive REV | tar -x -C DIR``); both run with the current venv's
packages, and the tree's own ``lerobot_matt`` code is imported by a path finder placed ahead of the
editable install. The runs alternate their order so both trees see the same machine load; medians are
reported, with the new/old ratio (the figure to quote: absolute rates hold only for the machine).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

# Runs lerobot-matt with TREE's code: python -c LAUNCHER TREE ARGS...
LAUNCHER = r"""
import importlib.abc, importlib.util, sys
from pathlib import Path
tree = Path(sys.argv[1]).resolve()
roots = {"lerobot_matt": tree / "lerobot_matt", "lerobot_matt.envs": tree / "envs",
         "lerobot_matt.policies": tree / "policies",
         "lerobot_matt.dataset_builders": tree / "dataset_builders"}
class TreeFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        for pkg in sorted(roots, key=len, reverse=True):
            if name == pkg or name.startswith(pkg + "."):
                rest = name[len(pkg):].lstrip(".")
                base = roots[pkg].joinpath(*rest.split(".")) if rest else roots[pkg]
                if (base / "__init__.py").exists():
                    return importlib.util.spec_from_file_location(
                        name, base / "__init__.py", submodule_search_locations=[str(base)])
                if base.with_suffix(".py").exists():
                    return importlib.util.spec_from_file_location(name, base.with_suffix(".py"))
                return None
        return None
sys.meta_path.insert(0, TreeFinder())
import lerobot_matt
assert Path(lerobot_matt.__file__).resolve().is_relative_to(tree), lerobot_matt.__file__
from lerobot_matt.cli.main import main
sys.argv = ["lerobot-matt", *sys.argv[2:]]
sys.exit(main())
"""

ENV_ARGS = ["perf", "env", "--steps", "2000", "--repeats", "1", "--json"]
BUILD_ARGS = ["perf", "build", "--workers", "1", "--episodes-per-worker", "2", "--max-steps", "200"]
BUILD_ARGS += ["--repeats", "1", "--json"]


def _run(tree: Path, args: list[str]) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", HF_HUB_OFFLINE="1")
    cmd = [sys.executable, "-c", LAUNCHER, str(tree), *args]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
    return json.loads(out[out.index("{") :])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--runs", type=int, default=7)
    args = parser.parse_args()
    trees = {"old": args.old, "new": args.new}
    rates: dict[str, dict[str, list[float]]] = {t: {"env": [], "build": []} for t in trees}
    for i in range(args.runs):
        for name in ("old", "new") if i % 2 == 0 else ("new", "old"):
            rates[name]["env"].append(_run(trees[name], ENV_ARGS)["cpu_steps_per_s"])
            rates[name]["build"].append(_run(trees[name], BUILD_ARGS)["workers"]["1"]["frames_per_s"])
        print(f"run {i + 1}/{args.runs} done", file=sys.stderr, flush=True)
    for key, label in (("env", "env CPU steps/s"), ("build", "build frames/s (1 worker)")):
        old, new = (statistics.median(rates[t][key]) for t in ("old", "new"))
        print(f"{label}: old {old:.1f}  new {new:.1f}  new/old {new / old:.3f}")


if __name__ == "__main__":
    main()
