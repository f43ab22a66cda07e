"""results.md (tables ready to paste), results.csv (long form), episodes.csv and results.json.

Every tracking metric is written under the name of its formula (``metric_names``): ``table_*`` (the
paper's Table), ``*_per_step`` (the paper's per-step formulas), ``released_*`` (the released scripts'
per-episode average). ``results.json`` carries ``format_version`` (``RESULTS_FORMAT_VERSION``) and each
name's formula, so a reader can refuse a file of another layout by name."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from lerobot_matt.envs.world import metrics as M
from lerobot_matt.evaluation.episode_metrics import BEHAVIOUR_METRICS, EpisodeResult
from lerobot_matt.evaluation.method_summary import PAPER_METRICS, MethodSummary
from lerobot_matt.evaluation.metric_names import AGGREGATIONS, PER_STEP, RELEASED, TABLE, all_formulas
from lerobot_matt.evaluation.stats import EpisodeStat, PooledInterval

RESULTS_FORMAT = "lerobot-matt-results"
# 1 (no format key): the metrics were "rmse" / "nll" / "entropy" in every aggregation; 2: named for
# their formula (metric_names).
RESULTS_FORMAT_VERSION = 2


def _num(x: float, digits: int = 3) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.{digits}f}"


def _pm(mean: float, std: float, digits: int = 3) -> str:
    if not math.isfinite(mean):
        return "n/a"
    return _num(mean, digits) if not math.isfinite(std) else f"{mean:.{digits}f} ± {std:.{digits}f}"


def _stat_cell(s: EpisodeStat, digits: int = 3, n_total: int | None = None) -> str:
    cell = _pm(s.mean, s.std, digits)
    if math.isfinite(s.ci_low):
        cell += f" [{s.ci_low:.{digits}f}, {s.ci_high:.{digits}f}]"
    if n_total is not None and s.n != n_total:
        cell += f" (n={s.n})"
    return cell


def _interval_cell(cell: str, ci: PooledInterval, digits: int = 3) -> str:
    if math.isfinite(ci.ci_low):
        cell += f" [{ci.ci_low:.{digits}f}, {ci.ci_high:.{digits}f}]"
    return cell


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def markdown_report(summaries: Sequence[MethodSummary], meta: Mapping[str, Any]) -> str:
    """The whole results.md text."""
    lines = [
        "# Evaluation results",
        "",
        f"map `{meta['map']}` · protocol `{meta['protocol']}` · {meta['n_episodes']} episodes "
        f"(seeds {meta['seeds_text']}) · {meta['max_steps']} steps + the spawn state"
        + (f" · sampling seed {meta['sampling_seed']}" if meta.get("sampling_seed") else "")
        + (f" · ATen kernels `{meta['compute']['aten_cpu_capability']}`" if meta.get("compute") else ""),
        "",
        "## The paper's Table (reference aggregation)",
        "",
        "Per target: time average over every recorded timestep, detected or not (undetected: the "
        "Kalman prior, covariance eigenvalues clipped to 250²); pooled over all targets of all episodes; "
        "mean ± population std; N = targets. This is how the authors' released evaluation code "
        "computes the paper's Table. [95 % CI] of the mean with the episodes as independent draws "
        "(the targets of one episode are not independent: a cluster-robust ratio interval).",
        "",
    ]
    rows = []
    for s in summaries:
        t = s.reference_table
        rows.append(
            [s.method, str(t["rmse"].n)]
            + [_interval_cell(_pm(t[k].mean, t[k].std), s.reference_table_ci[k]) for k in PAPER_METRICS]
        )
    lines += _table(["Method", "N", *[TABLE[k].label for k in PAPER_METRICS]], rows)
    lines += [
        "",
        "## The paper's formulas (per step, averaged over the episode)",
        "",
        "Per step: RMSE = mean ||y - mu|| over the detected set I^(D) (steps without a detection are "
        "skipped; n = episodes with one), NLL and entropy summed over the targets with undetected ones "
        "as N(0, Σ̄) (entropy as the paper writes it: log det). Mean ± std over episodes [95 % CI].",
        "",
    ]
    rows = [
        [s.method, str(s.n_episodes)] + [_stat_cell(s.paper[k], n_total=s.n_episodes) for k in PAPER_METRICS]
        for s in summaries
    ]
    lines += _table(["Method", "Episodes", *[PER_STEP[k].label for k in PAPER_METRICS]], rows)
    lines += [
        "",
        "## The released eval scripts' per-episode average",
        "",
        "Per episode: sqrt(mean squared error), mean NLL and mean entropy over all existing (t, k) pairs "
        "(reference terms); mean ± std over episodes [95 % CI].",
        "",
    ]
    rows = [
        [s.method, str(s.n_episodes)] + [_stat_cell(s.reference_episode[k]) for k in PAPER_METRICS]
        for s in summaries
    ]
    lines += _table(["Method", "Episodes", *[RELEASED[k].label for k in PAPER_METRICS]], rows)
    lines += ["", "## Behaviour (mean ± std over episodes [95 % CI])", ""]
    groups = (
        ("detected_fraction", "tracked_fraction", "targets_ever_detected", "first_detection_step"),
        ("explored_fraction", "collisions", "collision_freeze", "freeze_step", "collision_terminated"),
        ("path_length", "episode_steps"),
    )
    for keys in groups:
        rows = []
        for s in summaries:
            row = [s.method]
            for k in keys:
                digits = 3 if "fraction" in k or k in ("collision_freeze", "collision_terminated") else 1
                row.append(_stat_cell(s.behaviour[k], digits, n_total=s.n_episodes))
            if "targets_ever_detected" in keys:
                row.append(f"{s.targets_ever_detected} / {s.n_targets}")
            rows.append(row)
        header = ["Method", *[BEHAVIOUR_METRICS[k][0] for k in keys]]
        if "targets_ever_detected" in keys:
            header.append("ever detected (total)")
        lines += [*_table(header, rows), ""]
    lines += [f"* **{short}**: {desc}" for short, desc in BEHAVIOUR_METRICS.values()]
    lines += [""]
    lines += [
        f"* **{m.label}** (`{m.key}`): {m.formula}" for names in AGGREGATIONS.values() for m in names.values()
    ]
    lines += [
        "",
        f"Wall time per method [s]: {', '.join(f'{s.method} {s.wall_s:.0f}' for s in summaries)}",
        "",
    ]
    return "\n".join(lines)


def _csv_rows(summaries: Sequence[MethodSummary]) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for s in summaries:
        for k in PAPER_METRICS:
            t: M.Summary = s.reference_table[k]
            ci = s.reference_table_ci[k]
            rows.append(
                {
                    "method": s.method,
                    "aggregation": "reference_table",
                    "metric": TABLE[k].key,
                    "mean": t.mean,
                    "std": t.std,
                    "ci_low": ci.ci_low if math.isfinite(ci.ci_low) else "",
                    "ci_high": ci.ci_high if math.isfinite(ci.ci_high) else "",
                    "n": t.n,
                }
            )
        groups: tuple[tuple[str, Mapping[str, EpisodeStat]], ...] = (
            ("paper_episode", s.paper),
            ("reference_episode", s.reference_episode),
            ("behaviour", s.behaviour),
        )
        for name, stats in groups:
            names = AGGREGATIONS.get(name)
            for k, st in stats.items():
                rows.append(
                    {
                        "method": s.method,
                        "aggregation": name,
                        "metric": names[k].key if names is not None else k,
                        "mean": st.mean,
                        "std": st.std,
                        "ci_low": st.ci_low,
                        "ci_high": st.ci_high,
                        "n": st.n,
                    }
                )
    return rows


def _episode_row(r: EpisodeResult) -> dict[str, Any]:
    row: dict[str, Any] = {"method": r.method, "episode": r.episode, "seed": r.seed, "n_targets": r.n_targets}
    row.update({PER_STEP[k].key: v for k, v in r.paper.items()})
    row.update({RELEASED[k].key: v for k, v in r.reference_episode.items()})
    row.update(r.behaviour)
    row["wall_s"] = r.wall_s
    return row


def _jsonable(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    return x


def write_results(
    out_dir: Path,
    summaries: Sequence[MethodSummary],
    episodes: Sequence[EpisodeResult],
    meta: Mapping[str, Any],
) -> dict[str, Path]:
    """Write results.md, results.csv, episodes.csv and results.json; returns their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {
        "md": out_dir / "results.md",
        "csv": out_dir / "results.csv",
        "episodes_csv": out_dir / "episodes.csv",
        "json": out_dir / "results.json",
    }
    paths["md"].write_text(markdown_report(summaries, meta), encoding="utf-8")
    rows = _csv_rows(summaries)
    with paths["csv"].open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    ep_rows = [_episode_row(r) for r in sorted(episodes, key=lambda r: (r.method, r.episode))]
    with paths["episodes_csv"].open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(ep_rows[0]))
        writer.writeheader()
        writer.writerows(ep_rows)
    payload = {
        "format": RESULTS_FORMAT,
        "format_version": RESULTS_FORMAT_VERSION,
        "metrics": all_formulas(),
        "meta": dict(meta),
        "methods": [
            {
                "method": s.method,
                "n_episodes": s.n_episodes,
                "n_targets": s.n_targets,
                "targets_ever_detected": s.targets_ever_detected,
                "seeds": list(s.seeds),
                "wall_s": s.wall_s,
                "reference_table": {
                    TABLE[k].key: {**asdict(v), **asdict(s.reference_table_ci[k])}
                    for k, v in s.reference_table.items()
                },
                "paper_episode": {PER_STEP[k].key: asdict(v) for k, v in s.paper.items()},
                "reference_episode": {RELEASED[k].key: asdict(v) for k, v in s.reference_episode.items()},
                "behaviour": {k: asdict(v) for k, v in s.behaviour.items()},
            }
            for s in summaries
        ],
        "episodes": ep_rows,
    }
    paths["json"].write_text(json.dumps(_jsonable(payload), indent=2), encoding="utf-8")
    return paths
