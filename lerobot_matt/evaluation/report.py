"""From the episodes of a run (or of several merged runs) to every output file: the per-method
summaries, results.md / .csv / episodes.csv / results.json, the archive and the figures.

One function for ``lerobot-matt evaluate`` and ``lerobot-matt merge-results``, so a merge of runs gives
exactly the files a single run over the same episodes gives."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, cast

from lerobot_matt.evaluation.archive import save_archive
from lerobot_matt.evaluation.env_factory import make_eval_env
from lerobot_matt.evaluation.episode_metrics import EpisodeResult
from lerobot_matt.evaluation.explored_curves import write_run_explored_curves
from lerobot_matt.evaluation.method_summary import MethodSummary, summarize_method
from lerobot_matt.evaluation.writers import write_results


def write_report(
    out_dir: Path,
    methods: Sequence[str],
    results: Sequence[EpisodeResult],
    meta: Mapping[str, Any],
) -> tuple[list[MethodSummary], dict[str, Path]]:
    """``methods`` are the labels in report order; ``meta`` the run settings (``results.json`` meta)."""
    from lerobot_matt.evaluation.plots import plot_nll_over_time, plot_trajectories

    summaries = [summarize_method(m, [r for r in results if r.method == m]) for m in methods]
    files = write_results(out_dir, summaries, results, meta)
    files["archive"] = save_archive(out_dir, methods, results, meta)
    order = list(methods)
    plotted = sorted(
        (r for r in results if r.episode == meta["plot_episode"]), key=lambda r: order.index(r.method)
    )
    files["nll_plot"] = plot_nll_over_time(plotted, out_dir / "nll_over_time.png")
    env = make_eval_env(meta["map"], meta["protocol"], meta["max_steps"])
    try:
        files["trajectory_plot"] = plot_trajectories(
            plotted, cast(Any, env.unwrapped).occupancy, out_dir / "trajectories.png"
        )
        files |= write_run_explored_curves(out_dir, methods, results, dict(meta), env.unwrapped)
    finally:
        env.close()
    return summaries, files
