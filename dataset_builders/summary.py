"""A readable summary of a built dataset (``lerobot-matt info``): LeRobot's counts and features, then
what only our metadata knows: experts, maps, the noise settings and the provenance.

LeRobot 0.6.1 has no dataset summary of this kind: ``lerobot-info`` reports the system (versions, GPU),
and ``lerobot-edit-dataset --operation.type info`` prints counts, fps and size but an empty feature list
for our datasets."""

from __future__ import annotations

import collections
import json
from pathlib import Path
from typing import Any

from lerobot_matt.dataset_builders.provenance import BUILD_META, EPISODES_META, read_jsonl


def _fmt(params: dict[str, Any] | None, keys: tuple[str, ...]) -> str:
    if not params:
        return "-"
    return ", ".join(f"{k} {params[k]}" for k in keys if k in params)


def summary_lines(root: Path) -> list[str]:
    info = json.loads((root / "meta" / "info.json").read_text())
    build_path = root / BUILD_META
    if not build_path.is_file():
        raise FileNotFoundError(f"{build_path} not found: {root} is not a dataset built by lerobot-matt")
    build = json.loads(build_path.read_text())
    rows = read_jsonl(root / EPISODES_META)
    lines = [
        f"dataset {root}",
        f"  episodes {info['total_episodes']}, frames {info['total_frames']}, fps {info['fps']}, "
        f"tasks {info['total_tasks']}, format {info['codebase_version']}",
        "  features:",
    ]
    lines += [f"    {k:<26} {v['dtype']:<8} {tuple(v['shape'])}" for k, v in info["features"].items()]
    per = collections.Counter((r["expert"], r["map_spec"]) for r in rows)
    lines.append("  episodes per expert and map (meta/matt_episodes.jsonl):")
    lines += [f"    {e:<12} {m}: {n}" for (e, m), n in sorted(per.items())]
    maps = sorted({r.get("map_id", r["map_spec"]) for r in rows})
    lines.append(
        f"  distinct maps: {len(maps)}" + (f" ({', '.join(maps[:4])}{' ...' if len(maps) > 4 else ''})")
    )
    lines.append(f"  end reasons: {dict(collections.Counter(r.get('end_reason', '?') for r in rows))}")
    cfg = build["build_config"]
    lines.append(
        f"  action noise (DART): {_fmt(cfg.get('perturbation'), tuple(cfg.get('perturbation', {})))}"
    )
    lines.append(f"  noisy episodes: {sum(bool(r.get('perturbation', {}).get('noisy')) for r in rows)}")
    dagger = cfg.get("dagger") or {}
    if dagger.get("policy"):
        steps = sum(int(r.get("dagger", {}).get("policy_steps", 0)) for r in rows)
        lines.append(
            f"  DAgger: policy {dagger['policy']} drove (expert_mix {dagger['expert_mix']}), "
            f"{steps} policy steps, labels from the experts"
        )
    env = build.get("env_params") or {}
    lines.append(
        f"  target noise: {_fmt(env.get('targets'), ('measurement_noise_std', 'sigma_low', 'sigma_high'))}"
    )
    lines.append(
        f"  Kalman filter: {_fmt(env.get('kalman'), ('process_noise', 'measurement_noise', 'sigma_bar_px'))}"
    )
    lines.append(f"  agent: {_fmt(env.get('agent'), ('max_step', 'momentum', 'collision_mode'))}")
    git = build.get("git", {})
    versions = ", ".join(f"{k} {v}" for k, v in build.get("versions", {}).items() if v)
    lines += [
        f"  built by: git {git.get('commit')} (dirty {git.get('dirty')}); {versions}",
        f"  rebuild: {build.get('rebuild')}",
    ]
    for step in build.get("edits", []):
        sources = ", ".join(s["root"] for s in step["sources"])
        lines.append(f"  edited: {step['operation']} of {sources}")
    return lines
