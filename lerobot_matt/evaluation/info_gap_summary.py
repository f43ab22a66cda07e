"""Summaries of ``info_gap.EpisodeGoals`` per expert x map family x decision kind: the share of decisions
whose goal lies outside the ego map with its 95 % interval over episodes, how far the goals are, and
the share an agent-centred square of a given size would hold; the table, ``info_gap.json`` and
``info_gap.md``."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_matt.evaluation.info_gap import GOAL_KINDS, EpisodeGoals, InfoGapConfig
from lerobot_matt.evaluation.runner import seeds_text
from lerobot_matt.evaluation.stats import pooled_interval

DECISION_KINDS = ("explore", "track", "all")
# Half sides [px] of agent-centred, heading-aligned squares (128 is the ego map itself; an overview of
# N cells of P px has half side N * P / 2, e.g. 64 cells of 20 px: 640, of 40 px: 1280).
OVERVIEW_HALF_SIDES_PX = (128, 256, 512, 640, 1024, 1280)
# Decisions are also split by the episode step, in windows of this many steps.
STEP_WINDOW = 250
INFO_GAP_JSON = "info_gap.json"
INFO_GAP_MD = "info_gap.md"


@dataclass(frozen=True)
class GapRow:
    """One expert x family x decision kind (``explore``, ``track`` or ``all`` decisions).

    Attributes:
        n_episodes: episodes with at least one such decision; n_decisions: their decisions.
        outside: share of the decisions with the goal outside the ego map, pooled over the episodes;
            ci_low / ci_high: its 95 % interval with the episodes as the independent draws
            (``stats.pooled_interval``; NaN with fewer than two episodes).
        distance_*_px: percentiles of the agent -> goal distance over the decisions.
        extent_*_px: percentiles of the goal's ego-frame extent max(|along|, |across|).
        within: half side [px] -> share of the goals inside that agent-centred, heading-aligned square.
        goal_kinds: decisions per ``Expert.goal_kind``; goal_kinds_outside: those with the goal outside.
        outside_by_window: "first-last" step -> share outside among the decisions of those steps
            (windows of ``STEP_WINDOW`` steps; when in the episode the goals leave the ego map).
    """

    expert: str
    family: str
    decision: str
    n_episodes: int
    n_decisions: int
    outside: float
    ci_low: float
    ci_high: float
    distance_median_px: float
    distance_p90_px: float
    extent_median_px: float
    extent_p90_px: float
    extent_p99_px: float
    extent_max_px: float
    within: dict[int, float]
    goal_kinds: dict[str, int]
    goal_kinds_outside: dict[str, int]
    outside_by_window: dict[str, float]


def _mask(ep: EpisodeGoals, decision: str) -> np.ndarray:
    if decision == "explore":
        return ~ep.track
    if decision == "track":
        return ep.track
    return np.ones_like(ep.track)


def _row(expert: str, family: str, decision: str, episodes: Sequence[EpisodeGoals]) -> GapRow | None:
    picked = [(ep, _mask(ep, decision)) for ep in episodes]
    picked = [(ep, m) for ep, m in picked if m.any()]
    if not picked:
        return None
    outside = [(~ep.inside[m]).astype(np.float64) for ep, m in picked]
    dist = np.concatenate([ep.distance_px[m] for ep, m in picked])
    extent = np.concatenate([ep.extent_px[m] for ep, m in picked])
    kinds = np.concatenate([ep.kind[m] for ep, m in picked])
    off = np.concatenate(outside).astype(bool)
    present = [(i, k) for i, k in enumerate(GOAL_KINDS) if np.any(kinds == i)]
    window = np.concatenate([ep.step[m] for ep, m in picked]) // STEP_WINDOW
    by_window = {
        f"{w * STEP_WINDOW}-{(w + 1) * STEP_WINDOW - 1}": float(off[window == w].mean())
        for w in np.unique(window)
    }
    n = int(dist.size)
    interval = pooled_interval(outside)
    d50, d90 = np.percentile(dist, [50, 90])
    e50, e90, e99 = np.percentile(extent, [50, 90, 99])
    return GapRow(
        expert=expert,
        family=family,
        decision=decision,
        n_episodes=len(picked),
        n_decisions=n,
        outside=float(np.concatenate(outside).mean()),
        ci_low=interval.ci_low,
        ci_high=interval.ci_high,
        distance_median_px=float(d50),
        distance_p90_px=float(d90),
        extent_median_px=float(e50),
        extent_p90_px=float(e90),
        extent_p99_px=float(e99),
        extent_max_px=float(extent.max()),
        within={h: float(np.mean(extent < h)) for h in OVERVIEW_HALF_SIDES_PX},
        goal_kinds={k: int(np.sum(kinds == i)) for i, k in present},
        goal_kinds_outside={k: int(np.sum(off & (kinds == i))) for i, k in present},
        outside_by_window=by_window,
    )


def summarize_goals(episodes: Sequence[EpisodeGoals]) -> list[GapRow]:
    """Rows per expert, then family (both in order of appearance), then ``DECISION_KINDS``; a kind an
    expert never decides in (the frontier expert never tracks) has no row."""
    experts = list(dict.fromkeys(ep.expert for ep in episodes))
    families = list(dict.fromkeys(ep.family for ep in episodes))
    rows = []
    for expert in experts:
        for family in families:
            group = [ep for ep in episodes if ep.expert == expert and ep.family == family]
            for decision in DECISION_KINDS:
                row = _row(expert, family, decision, group) if group else None
                if row is not None:
                    rows.append(row)
    return rows


def _pct(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{100 * x:.1f}"


def format_gap_table(rows: Sequence[GapRow]) -> str:
    """Markdown: the share outside the ego map with its interval, the distances, the extents."""
    lines = [
        "| expert | maps | decisions | episodes | n | goal outside the ego map % [95 % CI] "
        "| distance median / p90 px | ego extent median / p90 / p99 / max px |",
        "|---|---|---|---:|---:|---|---|---|",
    ]
    for r in rows:
        ci = f"[{_pct(r.ci_low)}, {_pct(r.ci_high)}]"
        lines.append(
            f"| {r.expert} | {r.family} | {r.decision} | {r.n_episodes} | {r.n_decisions} "
            f"| {_pct(r.outside)} {ci} | {r.distance_median_px:.0f} / {r.distance_p90_px:.0f} "
            f"| {r.extent_median_px:.0f} / {r.extent_p90_px:.0f} / {r.extent_p99_px:.0f} / "
            f"{r.extent_max_px:.0f} |"
        )
    return "\n".join(lines)


def format_within_table(rows: Sequence[GapRow]) -> str:
    """Markdown: per row the share of goals an agent-centred square of each half side holds."""
    lines = [
        "| expert | maps | decisions | " + " | ".join(f"{h} px" for h in OVERVIEW_HALF_SIDES_PX) + " |",
        "|---|---|---|" + "---:|" * len(OVERVIEW_HALF_SIDES_PX),
    ]
    for r in rows:
        cells = " | ".join(_pct(r.within[h]) for h in OVERVIEW_HALF_SIDES_PX)
        lines.append(f"| {r.expert} | {r.family} | {r.decision} | {cells} |")
    return "\n".join(lines)


def format_goal_kind_table(rows: Sequence[GapRow]) -> str:
    """Markdown: per expert x family (all decisions) and goal kind, the decisions and % outside."""
    lines = ["| expert | maps | goal kind | decisions | goal outside % |", "|---|---|---|---:|---:|"]
    for r in rows:
        if r.decision != "all":
            continue
        for kind, n in r.goal_kinds.items():
            share = _pct(r.goal_kinds_outside[kind] / n)
            lines.append(f"| {r.expert} | {r.family} | {kind} | {n} | {share} |")
    return "\n".join(lines)


def format_window_table(rows: Sequence[GapRow]) -> str:
    """Markdown: per row the share outside in each window of episode steps."""
    windows = list(dict.fromkeys(w for r in rows for w in r.outside_by_window))
    lines = [
        "| expert | maps | decisions | " + " | ".join(f"steps {w}" for w in windows) + " |",
        "|---|---|---|" + "---:|" * len(windows),
    ]
    for r in rows:
        cells = " | ".join(_pct(r.outside_by_window[w]) if w in r.outside_by_window else "" for w in windows)
        lines.append(f"| {r.expert} | {r.family} | {r.decision} | {cells} |")
    return "\n".join(lines)


def _meta(cfg: InfoGapConfig) -> dict[str, Any]:
    from lerobot_matt.envs.presets import make_params

    ego = make_params(cfg.protocol).ego
    return {
        "maps": list(cfg.maps),
        "seeds": list(cfg.seeds),
        "experts": list(cfg.experts),
        "protocol": cfg.protocol,
        "max_steps": cfg.max_steps,
        "ego_map": {"size": ego.size, "px_per_cell": ego.px_per_cell},
        "overview_half_sides_px": list(OVERVIEW_HALF_SIDES_PX),
        "step_window": STEP_WINDOW,
    }


def _episode_entry(ep: EpisodeGoals) -> dict[str, Any]:
    entry: dict[str, Any] = {
        "expert": ep.expert,
        "map": ep.map_spec,
        "family": ep.family,
        "plan": ep.plan,
        "seed": ep.seed,
        "explored": ep.explored,
    }
    for decision in ("explore", "track"):
        m = _mask(ep, decision)
        entry[decision] = {"decisions": int(m.sum()), "outside": int((~ep.inside[m]).sum())}
    return entry


def write_info_gap(
    out_dir: Path, cfg: InfoGapConfig, episodes: Sequence[EpisodeGoals], rows: Sequence[GapRow]
) -> dict[str, Path]:
    """``info_gap.json`` (meta, rows, per-episode counts) and ``info_gap.md`` (the two tables)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    meta = _meta(cfg)
    payload = {
        "meta": meta,
        "rows": [asdict(r) for r in rows],
        "episodes": [_episode_entry(ep) for ep in episodes],
    }
    json_path = out_dir / INFO_GAP_JSON
    json_path.write_text(json.dumps(payload, indent=2, allow_nan=True) + "\n", encoding="utf-8")
    size, ppc = meta["ego_map"]["size"], meta["ego_map"]["px_per_cell"]
    md = [
        "# Information gap: expert goals outside the policy's ego map",
        "",
        f"Protocol `{cfg.protocol}`, {cfg.max_steps} steps, seeds {seeds_text(cfg.seeds)}; maps: "
        + ", ".join(f"`{m}`" for m in cfg.maps)
        + f". Ego map: {size} x {size} cells of {ppc} px ({size * ppc} px square, heading along +x).",
        "",
        format_gap_table(rows),
        "",
        "Share of the goals inside an agent-centred, heading-aligned square of half side H:",
        "",
        format_within_table(rows),
        "",
        "Per goal kind (`Expert.goal_kind`; look and hold goals are near the agent by construction):",
        "",
        format_goal_kind_table(rows),
        "",
        "Goal outside the ego map, % of the decisions in each window of episode steps:",
        "",
        format_window_table(rows),
        "",
    ]
    md_path = out_dir / INFO_GAP_MD
    md_path.write_text("\n".join(md), encoding="utf-8")
    return {"json": json_path, "markdown": md_path}
