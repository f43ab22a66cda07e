"""The end of ``make demo``: a 5-line summary and ``index.html``, a static page of the results.

Everything is read back from what the evaluations wrote: the methods and their rows of the paper's
Table from ``lerobot-matt evaluate``'s ``results.json`` (in its order), the videos, ``pc_success`` and
the per-episode metrics from each ``lerobot-eval`` run (``eval_info.json`` and the
``episode_metrics.jsonl`` beside it). A method or a ``lerobot-eval`` run added to the demo therefore
shows up without touching this module. The page links every file by a path relative to itself, so it
opens from disk in a browser (no server) and keeps working when the output folder is moved whole.

The two kinds of numbers on the page are two formulas, and every column says which: the ``lerobot-eval``
episodes show the paper's per-step formulas averaged over the episode (``rmse_per_step_px``, ...), the
evaluation the paper's Table (``Table RMSE [px]``, ...: the authors' per-target terms, time-averaged over
every step and pooled over the targets). A tracked episode scores a per-step RMSE of a few px and a
Table RMSE of hundreds (``lerobot_matt.evaluation.metric_names``).
"""

from __future__ import annotations

import html
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import quote

from lerobot_matt.envs.episode_summary import EPISODE_METRICS
from lerobot_matt.evaluation.metric_names import TABLE
from lerobot_matt.evaluation.writers import RESULTS_FORMAT_VERSION

# The Table's metrics in column order (keyed as MethodSummary keys them).
TABLE_METRICS = ("rmse", "nll", "entropy")
# The per-episode table of a lerobot-eval run: the env's episode metrics, in their order.
_EPISODE_COLUMNS = ("seed", *EPISODE_METRICS)


@dataclass(frozen=True)
class TableRow:
    """One method's row of the paper's Table (reference aggregation): (mean, std) per metric, N targets."""

    method: str
    n_targets: int
    cells: dict[str, tuple[float, float]]


@dataclass(frozen=True)
class LerobotEvalRun:
    """One ``lerobot-eval`` output folder, as read back from its files."""

    folder: Path
    pc_success: float
    n_episodes: int
    videos: tuple[Path, ...]
    episodes: tuple[dict[str, Any], ...]


def _number(value: Any) -> float:
    # results.json writes NaN as null.
    return math.nan if value is None else float(value)


@dataclass(frozen=True)
class Evaluation:
    """One ``lerobot-matt evaluate`` output folder: its ``meta`` block and one row per method."""

    folder: Path
    meta: dict[str, Any]
    rows: tuple[TableRow, ...]


def read_evaluation(results_json: Path) -> Evaluation:
    """The rows of a ``lerobot-matt evaluate`` results.json, in its method order.

    A results.json of another ``format_version`` (one written before the metrics were named for their
    formula has none) is a ValueError naming the file."""
    payload = json.loads(results_json.read_text(encoding="utf-8"))
    version = payload.get("format_version")
    if version != RESULTS_FORMAT_VERSION:
        raise ValueError(
            f"{results_json} has format_version {version!r}, this page reads {RESULTS_FORMAT_VERSION} "
            "(metric names that say their formula): re-run that evaluation (python -m lerobot_matt.demo "
            "--fresh redoes the demo's)"
        )
    rows = []
    for entry in payload["methods"]:
        table = entry["reference_table"]
        cells = {
            k: (_number(table[TABLE[k].key]["mean"]), _number(table[TABLE[k].key]["std"]))
            for k in TABLE_METRICS
        }
        n_targets = int(table[TABLE["rmse"].key]["n"])
        rows.append(TableRow(method=str(entry["method"]), n_targets=n_targets, cells=cells))
    if not rows:
        raise ValueError(f"{results_json} lists no method under 'methods'")
    return Evaluation(folder=results_json.parent, meta=payload["meta"], rows=tuple(rows))


def read_lerobot_eval(eval_info: Path) -> LerobotEvalRun:
    """``eval_info.json`` of one ``lerobot-eval`` run, plus its ``episode_metrics.jsonl`` when present."""
    info = json.loads(eval_info.read_text(encoding="utf-8"))
    overall = info["overall"]
    log = eval_info.parent / "episode_metrics.jsonl"
    episodes = (
        tuple(json.loads(line) for line in log.read_text(encoding="utf-8").splitlines() if line.strip())
        if log.is_file()
        else ()
    )
    for i, episode in enumerate(episodes):
        missing = [key for key in EPISODE_METRICS if key not in episode]
        if missing:
            raise ValueError(
                f"{log}: line {i + 1} lacks {missing} (an older version wrote 'rmse' / 'nll' / 'entropy' for "
                "the per-step formulas): re-run that lerobot-eval (python -m lerobot_matt.demo --fresh "
                "redoes the demo's)"
            )
    return LerobotEvalRun(
        folder=eval_info.parent,
        pc_success=float(overall["pc_success"]),
        n_episodes=int(overall["n_episodes"]),
        videos=tuple(Path(p) for p in overall.get("video_paths", [])),
        episodes=episodes,
    )


def _pm(cell: tuple[float, float]) -> str:
    mean, std = cell
    if not math.isfinite(mean):
        return "n/a"
    return f"{mean:.2f}" if not math.isfinite(std) else f"{mean:.2f} ± {std:.2f}"


def _shown(path: Path) -> str:
    """A path as the user typed it: relative to the working directory when it lies below it."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _best_nll(rows: Sequence[TableRow]) -> TableRow | None:
    finite = [r for r in rows if math.isfinite(r.cells["nll"][0])]
    return min(finite, key=lambda r: r.cells["nll"][0]) if finite else None


def summary_lines(rows: Sequence[TableRow], runs: Sequence[LerobotEvalRun], page: Path) -> list[str]:
    """Where the video is, the Table row of each method, and what to look at (5 lines for 3 methods)."""
    video = next((v for run in runs for v in run.videos), None)
    if video is None:
        first = "Video: none (no lerobot-eval run wrote one)"
    else:
        run = next(r for r in runs if video in r.videos)
        first = (
            f"Video: {_shown(video)} (lerobot-eval: pc_success {run.pc_success:.0f} % "
            f"of {run.n_episodes} episodes)"
        )
    width = max(len(r.method) for r in rows)
    lines = [first]
    for r in rows:
        cells = "  ".join(f"{TABLE[key].label} {_pm(r.cells[key])}" for key in TABLE_METRICS)
        lines.append(f"{r.method:<{width}}  {cells}  (N = {r.n_targets} targets)")
    best = _best_nll(rows)
    best_text = f"; the lowest Table NLL here is {best.method}'s" if best is not None else ""
    lines.append(
        f"Open {_shown(page)}: in the video and the trajectory figure, watch whether {rows[0].method} "
        "alternates, as in the paper, between exploring new rooms and staying on the targets it found, "
        f"which is where the NLL curve drops (lower is better in every column{best_text})."
    )
    return lines


def _href(target: Path, page: Path) -> str:
    if not target.exists():
        raise FileNotFoundError(f"the demo page would link a missing file: {target}")
    rel = os.path.relpath(target.resolve(), page.parent.resolve())
    return quote(Path(rel).as_posix())


def _table(header: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    rows = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in body)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"


def _episode_cell(value: Any) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.3f}" if abs(value) < 10 else f"{value:.2f}"
    return str(value)


def _run_section(run: LerobotEvalRun, page: Path) -> str:
    parts = [
        f"<h3>{html.escape(run.folder.name)}</h3>",
        f"<p><b>pc_success {run.pc_success:.0f} %</b> of {run.n_episodes} episodes "
        f'(<a href="{_href(run.folder / "eval_info.json", page)}">eval_info.json</a>). '
        "An episode succeeds when every target was detected at least once and it did not end in "
        "a collision.</p>",
    ]
    for video in run.videos:
        src = _href(video, page)
        parts.append(f'<video controls muted src="{src}" width="384"></video>')
        parts.append(f'<p class="small"><a href="{src}">{html.escape(video.name)}</a></p>')
    if run.episodes:
        log = _href(run.folder / "episode_metrics.jsonl", page)
        parts.append(
            f'<p>Per episode (<a href="{log}">episode_metrics.jsonl</a>). The <code>*_per_step</code> '
            "columns are the paper's per-step formulas (over the detected targets, undetected ones as "
            "N(0, Σ̄)) averaged over the episode, not the Table's per-target terms of the section "
            "below: a tracked episode's per-step RMSE is a few px, its Table RMSE hundreds.</p>"
        )
        body = [[_episode_cell(e.get(key)) for key in _EPISODE_COLUMNS] for e in run.episodes]
        parts.append(_table(_EPISODE_COLUMNS, body))
    return "\n".join(parts)


_STYLE = (
    "body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em;line-height:1.4}"
    "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:.25em .6em}"
    "th{background:#eee}img{max-width:100%;border:1px solid #ddd}.small{font-size:.85em;color:#555}"
)


def _figure(caption: str, path: Path, page: Path) -> str:
    src = _href(path, page)
    return (
        f'<figure><a href="{src}"><img src="{src}" alt="{html.escape(caption)}"></a>'
        f"<figcaption>{html.escape(caption)}</figcaption></figure>"
    )


def _evaluation_section(evaluation: Evaluation, page: Path) -> str:
    meta, rows = evaluation.meta, evaluation.rows
    table = _table(
        ["Method", "N targets", *[TABLE[k].label for k in TABLE_METRICS]],
        [[r.method, str(r.n_targets), *[_pm(r.cells[k]) for k in TABLE_METRICS]] for r in rows],
    )
    parts = [
        f"<h3>map <code>{html.escape(str(meta.get('map', '?')))}</code> · protocol "
        f"<code>{html.escape(str(meta.get('protocol', '?')))}</code> · {meta.get('n_episodes', '?')} "
        f"episodes of {meta.get('max_steps', '?')} steps</h3>",
        "<p>The paper's Table, as the authors computed it: the per-target terms of their evaluation "
        "(squared error, NLL and entropy of the raw Kalman belief), per target the time average over "
        "every step, detected or not; pooled over the targets; mean ± std. Lower is better. The paper's "
        "per-step formulas, the other aggregations and the behaviour metrics: "
        f'<a href="{_href(evaluation.folder / "results.md", page)}">results.md</a>.</p>',
        table,
    ]
    episode = meta.get("plot_episode", 0)
    for caption, name in (
        (f"Trajectories of every method in episode {episode}", "trajectories.png"),
        (f"NLL over time in episode {episode}", "nll_over_time.png"),
    ):
        parts.append(_figure(caption, evaluation.folder / name, page))
    return "\n".join(parts)


def write_index(
    page: Path,
    *,
    evaluations: Sequence[Evaluation],
    runs: Sequence[LerobotEvalRun],
    figures: Sequence[tuple[str, Path]] = (),
    links: Sequence[tuple[str, Path]] = (),
) -> Path:
    """Write the static page; every linked file must exist (FileNotFoundError otherwise)."""
    page.parent.mkdir(parents=True, exist_ok=True)
    sections = [
        "<h1>MATT-Diff demo</h1>",
        "<p>A small expert dataset, a briefly trained <code>matt_diff</code> policy, and its evaluation "
        "on a held-out map next to the baselines. The sizes fit a 2-core CPU and are far below the "
        "paper's, so the numbers are not the paper's.</p>",
        "<h2>LeRobot's own evaluation (lerobot-eval)</h2>",
        *([_run_section(run, page) for run in runs] or ["<p>No lerobot-eval run.</p>"]),
        "<h2>The paper's metrics (lerobot-matt evaluate)</h2>",
        *[_evaluation_section(e, page) for e in evaluations],
    ]
    if figures:
        sections.append("<h2>More figures</h2>")
        sections += [_figure(caption, path, page) for caption, path in figures]
    if links:
        items = "".join(
            f'<li><a href="{_href(path, page)}">{html.escape(label)}</a></li>' for label, path in links
        )
        sections += ["<h2>Files</h2>", f"<ul>{items}</ul>"]
    body = "\n".join(sections)
    page.write_text(
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>MATT-Diff demo</title>'
        f"<style>{_STYLE}</style></head><body>\n{body}\n</body></html>\n",
        encoding="utf-8",
    )
    return page


def build_report(
    page: Path,
    results_jsons: Sequence[Path],
    eval_infos: Sequence[Path],
    figures: Sequence[tuple[str, Path]] = (),
    links: Sequence[tuple[str, Path]] = (),
) -> list[str]:
    """Read every evaluation back, write the page, and return the summary lines."""
    if not results_jsons:
        raise ValueError("build_report needs at least one lerobot-matt evaluate results.json")
    evaluations = [read_evaluation(p) for p in results_jsons]
    runs = [read_lerobot_eval(p) for p in eval_infos]
    write_index(page, evaluations=evaluations, runs=runs, figures=figures, links=links)
    return summary_lines([row for e in evaluations for row in e.rows], runs, page)
