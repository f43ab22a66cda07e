"""Per-build totals of the episode provenance: expert fallbacks per kind and the recovery data.

One function turns the provenance rows into the totals that ``meta/matt_build.json``, the build summary
and the dataset card show, so the three always agree.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from typing import Any


def build_totals(rows: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """Totals over episode provenance rows (rows of older builds without a field count as 0)."""
    fallbacks: Counter[str] = Counter()
    decisions = noisy = near_wall = repaired = dropped = blocked = dagger = policy_steps = 0
    colliding = checked = 0
    for row in rows:
        fallbacks.update(row.get("expert_fallbacks", {}))
        decisions += int(row.get("expert_decisions", 0))
        perturbation = row.get("perturbation", {})
        noisy += bool(perturbation.get("noisy", False))
        near_wall += perturbation.get("start_xy_th") is not None
        repaired += int(row.get("stop_labels_repaired", 0))
        dropped += int(row.get("stop_frames_dropped", 0))
        blocked += int(row.get("collisions", 0))
        if "colliding_labels" in row:  # builds before the check have no count, not a zero
            checked += 1
            colliding += int(row["colliding_labels"])
        if "dagger" in row:
            dagger += 1
            policy_steps += int(row["dagger"].get("policy_steps", 0))
    return {
        "expert_decisions": decisions,
        "expert_fallbacks": dict(sorted(fallbacks.items())),
        "noisy_episodes": noisy,
        "near_wall_starts": near_wall,
        "stop_labels_repaired": repaired,
        "stop_frames_dropped": dropped,
        "blocked_steps": blocked,
        "dagger_episodes": dagger,
        "policy_steps": policy_steps,
        "colliding_labels": colliding,
        "episodes_label_checked": checked,
    }


def format_totals(totals: dict[str, Any]) -> list[str]:
    """Human-readable lines (build summary, dataset card)."""
    fb = totals["expert_fallbacks"]
    kinds = ", ".join(f"{k} {v}" for k, v in fb.items()) or "none"
    rate = sum(fb.values()) / totals["expert_decisions"] if totals["expert_decisions"] else 0.0
    lines = [
        f"expert fallbacks: {sum(fb.values())} in {totals['expert_decisions']} decisions "
        f"({100 * rate:.2f} %): {kinds}",
        f"recovery data: {totals['noisy_episodes']} noisy episodes, {totals['near_wall_starts']} near-wall "
        f"starts, {totals['blocked_steps']} blocked steps; stop labels repaired "
        f"{totals['stop_labels_repaired']}, trailing stop frames dropped {totals['stop_frames_dropped']}",
    ]
    if totals.get("episodes_label_checked"):
        lines.append(
            f"labels that would move the agent into a wall: {totals['colliding_labels']} "
            f"({totals['episodes_label_checked']} episodes checked)"
        )
    if totals.get("dagger_episodes"):
        lines.append(
            f"dagger data: {totals['dagger_episodes']} policy-driven episodes, {totals['policy_steps']} "
            "steps executed by the policy (labels from the experts)"
        )
    return lines
