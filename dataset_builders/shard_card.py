"""The dataset-card lines of a sharded build: a shard says which part of the plan it holds, a merged
dataset lists the shards it was merged from (``meta/matt_build.json`` ``build_config.shard`` /
``merged``)."""

from __future__ import annotations

from typing import Any


def shard_card_lines(build_meta: dict[str, Any]) -> list[str]:
    """Markdown lines for the card's description (empty for an ordinary build)."""
    shard = build_meta.get("build_config", {}).get("shard")
    if shard is not None:
        return [
            f"- **Shard {shard}** of a `--shard` build of {build_meta['build_config']['episodes']} "
            "episodes (plan indices in `meta/matt_episodes.jsonl` `index`); merge all shards with "
            "`lerobot-matt merge-datasets`"
        ]
    merged = build_meta.get("merged")
    if not merged:
        return []
    rows = [
        f"| {s['shard']} | `{s['repo_id']}` | {s['plan_indices'][0]}..{s['plan_indices'][1]} "
        f"| {s['episodes']} | {s['frames']} | `{(s.get('git') or {}).get('commit')}` |"
        for s in merged["shards"]
    ]
    return [
        f"- **Merged** from {len(merged['shards'])} shards with `{merged['tool']}` (lerobot "
        f"{merged['lerobot']}); equal to the unsharded build below (same plan, same seeds):",
        "",
        "| shard | repository | plan indices | episodes | frames | git commit |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
    ]
