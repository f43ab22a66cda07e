"""The dataset card (README.md): experts, maps, counts, provenance, the shards of a sharded build and the
full build config."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from huggingface_hub import DatasetCard
from lerobot.datasets.io_utils import load_info
from lerobot.datasets.utils import create_lerobot_dataset_card

from lerobot_matt.dataset_builders.build_totals import format_totals
from lerobot_matt.dataset_builders.features import EXPERT_TASKS

CARD_TAGS = ["matt-diff", "active-target-tracking", "expert-demonstrations", "lerobot_policy_matt_diff"]
LICENSE = "apache-2.0"


def shard_card_lines(build_meta: dict[str, Any]) -> list[str]:
    """Markdown lines for the card's description: a shard says which part of the plan it holds, a merged
    dataset lists the shards it was merged from (``meta/matt_build.json`` ``build_config.shard`` /
    ``merged``); empty for an ordinary build."""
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


def card_description(build_meta: dict[str, Any]) -> str:
    """Markdown for the card's "Dataset Description" section."""
    rows = build_meta.get("episodes_per_expert_and_map", [])
    table = "\n".join(f"| {r['expert']} | `{r['map']}` | {r['episodes']} |" for r in rows)
    git = build_meta.get("git", {})
    totals_lines = format_totals(build_meta["totals"]) if build_meta.get("totals") else []
    versions = ", ".join(f"{k} {v}" for k, v in build_meta.get("versions", {}).items() if v)
    return "\n".join(
        [
            "Expert demonstrations for MATT-Diff (multimodal active target tracking by diffusion policy): "
            "rollouts of the frontier, uncertainty-based hybrid and time-based hybrid planners in "
            "`lerobot_matt/Tracking-v0`. The `task` string of every frame names the expert's behaviour.",
            "",
            f"- **Episodes:** {build_meta.get('episodes')} · **frames:** {build_meta.get('frames')} · fps 10",
            "- **Experts (frame `task` string):** "
            + ", ".join(f"{e} (`{EXPERT_TASKS[e]}`)" for e in build_meta["build_config"]["experts"]),
            f"- **Maps:** {', '.join(m['spec'] for m in build_meta.get('maps', []))}",
            f"- **Built with:** {versions}; git commit `{git.get('commit')}` (dirty: {git.get('dirty')})",
            *(f"- **{line.split(':', 1)[0].capitalize()}:**{line.split(':', 1)[1]}" for line in totals_lines),
            "- **Recovery settings** (`build_config.perturbation`; DART: executed = label + noise, the label "
            "is the expert's clean action): "
            + ", ".join(f"{k} {v}" for k, v in build_meta["build_config"].get("perturbation", {}).items()),
            *(
                [
                    f"- **DAgger** (`build_config.dagger`): the policy `{dagger['policy']}` drove, with the "
                    f"expert's action executed with probability {dagger['expert_mix']}; every label is the "
                    "expert's action for the state reached"
                ]
                if (dagger := build_meta["build_config"].get("dagger") or {}).get("policy")
                else []
            ),
            *shard_card_lines(build_meta),
            "- **Ego map:** `observation.ego_map` is stored as uint8 codes; the env's float32 values are "
            "`codes / 255` (`lerobot_matt.dataset_builders.features.decode_ego_map`).",
            "",
            "| expert | map | episodes |",
            "|---|---|---|",
            table,
            "",
            "Rebuild exactly this dataset with:",
            "",
            f"```bash\n{build_meta.get('rebuild')}\n```",
            "",
            "Build config (also in `meta/matt_build.json`; per-episode provenance in "
            "`meta/matt_episodes.jsonl`):",
            "",
            f"```json\n{json.dumps(build_meta['build_config'], indent=2)}\n```",
        ]
    )


def make_card(root: Path, repo_id: str, build_meta: dict[str, Any]) -> DatasetCard:
    """The card LeRobot's ``push_to_hub`` publishes (same template, our description)."""
    return create_lerobot_dataset_card(
        tags=CARD_TAGS,
        dataset_info=load_info(root),  # just meta/info.json: LeRobotDatasetMetadata would load every episode
        license=LICENSE,
        repo_id=repo_id,
        dataset_description=card_description(build_meta),
    )


def write_card(root: Path, repo_id: str, build_meta: dict[str, Any]) -> Path:
    path = root / "README.md"
    path.write_text(str(make_card(root, repo_id, build_meta)))
    return path
