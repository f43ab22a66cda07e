"""Merge ``lerobot-matt evaluate`` runs over disjoint seeds (e.g. one per machine) into one report.

The runs must agree on everything but the seeds (map, protocol, episode length, methods and their
checkpoints, snapshots). Episodes are renumbered in the order the runs are given (run 1's seeds first),
which is the episode order of a single run with the concatenated ``--seeds``; the figures show the first
run's plotted episode. The output is written by the same ``report.write_report`` as a single run, so
tables, CSV/JSON and figures equal a single run's, apart from the wall times.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from lerobot_matt.evaluation.archive import RunArchive, load_archive
from lerobot_matt.evaluation.config import EvaluationInputError
from lerobot_matt.evaluation.report import write_report
from lerobot_matt.evaluation.runner import EvaluationOutput, seeds_text

# Settings that must be equal in every run (the seeds are what differs).
_SAME = ("map", "protocol", "max_steps", "methods", "sampling_seed")


def _check(runs: Sequence[tuple[Path, RunArchive]]) -> None:
    first_dir, first = runs[0]
    for run_dir, run in runs[1:]:
        for key in _SAME:
            if run.meta.get(key) != first.meta.get(key):
                raise EvaluationInputError(
                    f"{run_dir} was run with {key}={run.meta.get(key)!r}, {first_dir} with "
                    f"{first.meta.get(key)!r}: only runs that differ in --seeds can be merged"
                )
        if run.methods != first.methods:
            raise EvaluationInputError(
                f"{run_dir} reports methods {run.methods}, {first_dir} {first.methods}"
            )
    seen: dict[int, Path] = {}
    for run_dir, run in runs:
        for seed in run.meta["seeds"]:
            if seed in seen:
                raise EvaluationInputError(
                    f"seed {seed} is in both {seen[seed]} and {run_dir}: seeds must be disjoint"
                )
            seen[seed] = run_dir


def merge_runs(run_dirs: Sequence[Path], out_dir: Path) -> EvaluationOutput:
    """Read every run's ``episodes.npz``, renumber, and write the merged report to ``out_dir``."""
    if len(run_dirs) < 2:
        raise EvaluationInputError(f"merge needs at least 2 run directories, got {len(run_dirs)}")
    try:
        runs = [(Path(d), load_archive(Path(d))) for d in run_dirs]
    except (FileNotFoundError, ValueError) as exc:
        raise EvaluationInputError(str(exc)) from None
    _check(runs)
    results = []
    seeds: list[int] = []
    for _, run in runs:
        offset = len(seeds)
        results += [dataclasses.replace(r, episode=r.episode + offset) for r in run.results]
        seeds += list(run.meta["seeds"])
    first = runs[0][1].meta
    # Same keys, in the same order, as a single run's results.json meta (plus where it came from).
    meta: dict[str, Any] = {
        "map": first["map"],
        "protocol": first["protocol"],
        "seeds": seeds,
        "seeds_text": seeds_text(tuple(seeds)),
        "n_episodes": len(seeds),
        "max_steps": first["max_steps"],
        "sampling_seed": first["sampling_seed"],
        "methods": first["methods"],
        "plot_episode": first["plot_episode"],
        "workers": sum(int(run.meta["workers"]) for _, run in runs),
        "wall_s": sum(float(run.meta["wall_s"]) for _, run in runs),
        # One entry when every run ran on the same kernels and torch; None for a mix (see merged_from).
        "compute": first.get("compute")
        if all(r.meta.get("compute") == first.get("compute") for _, r in runs)
        else None,
        "merged_from": [
            {
                "dir": str(d),
                "seeds": list(run.meta["seeds"]),
                "wall_s": run.meta["wall_s"],
                "compute": run.meta.get("compute"),  # absent in runs of versions before the record
            }
            for d, run in runs
        ],
    }
    summaries, files = write_report(Path(out_dir), runs[0][1].methods, results, meta)
    return EvaluationOutput(summaries=summaries, episodes=results, files=files, wall_s=meta["wall_s"])
