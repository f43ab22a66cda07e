"""Explored fraction against the episode step, per method, from ``lerobot-matt evaluate`` runs.

The archive (``episodes.npz``) keeps each episode's poses, not its explored fraction per step. The
explored area is a function of the poses alone (each pose's FoV folded into the known map), so
``replay_explored`` recomputes it with the env's own ``reset_world`` / ``update_fov`` and every curve is
checked against the episode's recorded final ``explored_fraction``: a run replayed on another map or
protocol fails, naming the episode. An episode that ended early (a collision under ``paper``) keeps its
last value to the end: the curve is "explored by step t".
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_matt.envs.world import OccupancyMap, WorldParams, reset_world, update_fov
from lerobot_matt.evaluation.episode_metrics import EpisodeResult
from lerobot_matt.evaluation.stats import EpisodeStat, episode_stat

EXPLORED_PLOT = "explored_over_time.png"
# Steps of the printed / JSON summary (those beyond max_steps are left out).
SUMMARY_STEPS = (100, 250, 500, 750, 1000)
# The replay is the env's own computation, bit for bit on one machine (tests/evaluation); another CPU's
# vectorised sin / cos may move a FoV edge by a cell. A wrong map or protocol is off by far more.
_REPLAY_ATOL = 1e-3
_META_KEYS = ("map", "protocol", "max_steps", "seeds")


def replay_explored(pose: np.ndarray, occupancy: OccupancyMap, params: WorldParams) -> np.ndarray:
    """(T,) explored free fraction after each pose of ``pose`` (T, 3): the spawn's FoV, then each
    later pose's, folded into the known map exactly as the env does."""
    pose = np.asarray(pose, dtype=np.float64)
    if pose.ndim != 2 or pose.shape[1] != 3 or pose.shape[0] == 0:
        raise ValueError(f"pose must be a non-empty (T, 3) array, got shape {pose.shape}")
    state = reset_world(occupancy, params, 0, num_targets=0, robot_xy=pose[0, :2], robot_th=float(pose[0, 2]))
    n_free = occupancy.n_free
    out = np.empty(pose.shape[0], dtype=np.float64)
    out[0] = state.known_count / n_free
    for t in range(1, pose.shape[0]):
        state.pose = pose[t].copy()
        update_fov(state, occupancy, params)
        out[t] = state.known_count / n_free
    return out


@dataclass(frozen=True)
class ExploredCurves:
    """One method's curves: ``curves`` (E, max_steps + 1), one row per episode, ``seeds`` theirs."""

    label: str
    curves: np.ndarray
    seeds: tuple[int, ...]

    def stat_at(self, step: int) -> EpisodeStat:
        """Mean and 95 % interval over the episodes at ``step``."""
        return episode_stat(self.curves[:, step])


def method_curves(
    label: str,
    results: Sequence[EpisodeResult],
    occupancy: OccupancyMap,
    params: WorldParams,
    max_steps: int,
    source: str,
) -> ExploredCurves:
    """Replay every episode of one method (in episode order); ``source`` names the run in errors."""
    if not results:
        raise ValueError(f"{source}: method {label!r} has no episodes")
    rows, seeds = [], []
    for r in sorted(results, key=lambda r: r.episode):
        where = f"{source}: method {r.method!r} seed {r.seed}"
        try:
            curve = replay_explored(r.pose, occupancy, params)
        except ValueError as exc:
            raise ValueError(f"{where}: the poses do not replay on this map ({exc})") from exc
        recorded = r.behaviour["explored_fraction"]
        if not abs(curve[-1] - recorded) <= _REPLAY_ATOL:
            raise ValueError(
                f"{where}: the replayed explored fraction {curve[-1]!r} is not the recorded "
                f"{recorded!r} (another map or protocol than the run's?)"
            )
        if curve.size > max_steps + 1:
            raise ValueError(f"{where}: more than {max_steps} steps")
        full = np.full(max_steps + 1, curve[-1])
        full[: curve.size] = curve
        rows.append(full)
        seeds.append(int(r.seed))
    return ExploredCurves(label=label, curves=np.stack(rows), seeds=tuple(seeds))


def _band(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    stats = [episode_stat(curves[:, t]) for t in range(curves.shape[1])]
    return (
        np.array([s.mean for s in stats]),
        np.array([s.ci_low for s in stats]),
        np.array([s.ci_high for s in stats]),
    )


def plot_explored_over_time(curves: Sequence[ExploredCurves], path: Path, title: str) -> Path:
    """Mean explored fraction against the step per method, with its 95 % interval over episodes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not curves:
        raise ValueError("plot_explored_over_time needs at least one method")
    fig, ax = plt.subplots(figsize=(10.5, 5.0))
    for c in curves:
        mean, low, high = _band(c.curves)
        t = np.arange(mean.size)
        (line,) = ax.plot(t, mean, lw=1.4, label=f"{c.label} (n={c.curves.shape[0]})")
        if np.isfinite(low).any():
            ax.fill_between(t, low, high, color=line.get_color(), alpha=0.18, lw=0)
    ax.set_title(title)
    ax.set_xlabel("step")
    ax.set_ylabel("explored fraction of the free space")
    ax.set_ylim(0.0, 1.0)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)  # outside: never hides a curve
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def explored_summary(curves: Sequence[ExploredCurves]) -> dict[str, dict[str, dict[str, float]]]:
    """label -> step -> mean / ci_low / ci_high / n at the ``SUMMARY_STEPS`` the curves reach."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for c in curves:
        last = c.curves.shape[1] - 1
        steps = [s for s in SUMMARY_STEPS if s <= last] or [last]
        out[c.label] = {}
        for s in steps:
            st = c.stat_at(s)
            out[c.label][str(s)] = {"mean": st.mean, "ci_low": st.ci_low, "ci_high": st.ci_high, "n": st.n}
    return out


def format_explored_summary(summary: dict[str, dict[str, dict[str, float]]]) -> str:
    """Markdown: mean explored % [95 % CI] per method at the summary steps."""
    steps = list(dict.fromkeys(s for per in summary.values() for s in per))

    def cell(v: dict[str, float] | None) -> str:
        if v is None:
            return ""
        if math.isnan(v["ci_low"]):
            return f"{100 * v['mean']:.1f}"
        return f"{100 * v['mean']:.1f} [{100 * v['ci_low']:.1f}, {100 * v['ci_high']:.1f}]"

    lines = [
        "| method | " + " | ".join(f"step {s}" for s in steps) + " |",
        "|---|" + "---|" * len(steps),
    ]
    for label, per in summary.items():
        lines.append(f"| {label} | " + " | ".join(cell(per.get(s)) for s in steps) + " |")
    return "\n".join(lines)


def _labels(methods_per_run: Sequence[Sequence[str]], run_names: Sequence[str]) -> list[list[str]]:
    """A method label found in several runs is suffixed with its run's folder name."""
    counts: dict[str, int] = {}
    for methods in methods_per_run:
        for m in methods:
            counts[m] = counts.get(m, 0) + 1
    return [
        [m if counts[m] == 1 else f"{m} ({name})" for m in methods]
        for methods, name in zip(methods_per_run, run_names, strict=True)
    ]


def load_run_curves(run_dirs: Sequence[Path]) -> tuple[list[ExploredCurves], dict[str, Any]]:
    """The curves of every method of every run (``episodes.npz``), in run then report order, and the
    runs' shared meta. The runs must share map, protocol, max_steps and seeds (the same episodes)."""
    from lerobot_matt.evaluation.archive import load_archive
    from lerobot_matt.evaluation.env_factory import make_eval_env

    if not run_dirs:
        raise ValueError("load_run_curves needs at least one run folder")
    archives = [load_archive(Path(d)) for d in run_dirs]
    first = archives[0].meta
    for d, a in zip(run_dirs[1:], archives[1:], strict=True):
        for key in _META_KEYS:
            if a.meta.get(key) != first.get(key):
                raise ValueError(
                    f"{d}: {key} {a.meta.get(key)!r} differs from {run_dirs[0]}'s {first.get(key)!r}; "
                    "the curves compare methods on the same episodes"
                )
    labels = _labels([a.methods for a in archives], [Path(d).name for d in run_dirs])
    env = make_eval_env(first["map"], first["protocol"], int(first["max_steps"]))
    try:
        base: Any = env.unwrapped
        curves = [
            method_curves(
                label,
                [r for r in a.results if r.method == method],
                base.occupancy,
                base.params,
                int(first["max_steps"]),
                str(d),
            )
            for d, a, run_labels in zip(run_dirs, archives, labels, strict=True)
            for method, label in zip(a.methods, run_labels, strict=True)
        ]
    finally:
        env.close()
    return curves, {key: first.get(key) for key in _META_KEYS}


def plot_title(meta: dict[str, Any]) -> str:
    name = Path(str(meta["map"])).name
    n = len(meta["seeds"])
    return f"explored fraction over time, {name}, {meta['protocol']} protocol, {n} episodes (mean, 95 % band)"


def write_explored_curves(
    curves: Sequence[ExploredCurves], meta: dict[str, Any], path: Path
) -> dict[str, Path]:
    """The figure at ``path`` and the summary next to it (same name, ``.json``)."""
    png = plot_explored_over_time(curves, path, plot_title(meta))
    summary = {"meta": meta, "summary": explored_summary(curves)}
    js = Path(path).with_suffix(".json")
    js.write_text(json.dumps(summary, indent=2, allow_nan=True) + "\n", encoding="utf-8")
    return {"explored_plot": png, "explored_summary": js}


def write_run_explored_curves(
    out_dir: Path, methods: Sequence[str], results: Sequence[EpisodeResult], meta: dict[str, Any], env: Any
) -> dict[str, Path]:
    """``explored_over_time.png`` / ``.json`` of one run (``report.write_report``): ``env`` is the run's
    ``TrackingEnv`` (its occupancy and parameters)."""
    curves = [
        method_curves(
            m,
            [r for r in results if r.method == m],
            env.occupancy,
            env.params,
            int(meta["max_steps"]),
            str(out_dir),
        )
        for m in methods
    ]
    return write_explored_curves(curves, {k: meta.get(k) for k in _META_KEYS}, Path(out_dir) / EXPLORED_PLOT)
