"""Provenance: what built the dataset (package, commit, versions, full config, map hashes) and what made
each episode. Written to ``meta/matt_build.json``, ``meta/matt_episodes.jsonl`` and the dataset card."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import platform
import shlex
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.perturbation import PerturbationConfig
from lerobot_matt.envs.world.map_spec import parse_map_spec

BUILD_META = Path("meta") / "matt_build.json"
EPISODES_META = Path("meta") / "matt_episodes.jsonl"
FORMAT_VERSION = 1
_VERSIONED = ("lerobot_policy_matt_diff", "lerobot", "datasets", "numpy", "gymnasium", "ompl", "torch")


def _version(dist: str) -> str | None:
    try:
        return version(dist)
    except PackageNotFoundError:
        return None


def git_commit(path: Path | None = None) -> dict[str, Any]:
    """``{"commit": sha or None, "dirty": bool or None}`` of the source tree holding this package."""
    where = path or Path(__file__).resolve().parent
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        status = subprocess.run(
            ["git", "status", "--porcelain"],
            cwd=where,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    return {"commit": sha or None, "dirty": bool(status.strip())}


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def build_metadata(config: BuildConfig, env_params: dict[str, Any] | None) -> dict[str, Any]:
    """Dataset-level provenance (counts are added by the store)."""
    files = {m: parse_map_spec(m).path for m in config.maps}
    maps = [{"spec": m, "sha256": None if f is None else file_sha256(f)} for m, f in files.items()]
    return {
        "format_version": FORMAT_VERSION,
        "package": "lerobot_policy_matt_diff",
        "versions": {dist: _version(dist) for dist in _VERSIONED},
        "python": platform.python_version(),
        "git": git_commit(),
        "build_config": config.to_dict(),
        "recipe": config.recipe(),
        "maps": maps,
        "env_params": env_params,
        "rebuild": rebuild_command(config),
    }


def rebuild_command(config: BuildConfig) -> str:
    """The CLI line that rebuilds exactly this dataset (same recipe)."""
    parts = [
        "lerobot-matt build-dataset",
        f"--repo-id {config.repo_id}",
        "--root PATH",
        "--maps " + " ".join(config.maps),
        "--experts " + ",".join(config.experts),
        f"--episodes {config.episodes}",
        f"--max-steps {config.max_steps}",
        f"--seed {config.seed}",
    ]
    if config.shard is not None:
        parts.append(f"--shard {config.shard}")
    if config.source != "env":
        parts.append(f"--source {config.source}")
    if config.env_kwargs:
        parts.append("--env-kwargs '" + json.dumps(config.env_kwargs, sort_keys=True) + "'")
    # Every recovery field that differs from its default, spelled out (not --recovery, whose values may
    # change between versions).
    default = PerturbationConfig()
    for f in dataclasses.fields(PerturbationConfig):
        value = getattr(config.perturbation, f.name)
        if value != getattr(default, f.name):
            parts.append(f"--{f.name.replace('_', '-')} {value}")
    if config.dagger.active:
        parts.append(f"--dagger-policy {shlex.quote(str(config.dagger.policy))}")
        parts.append(f"--dagger-expert-mix {config.dagger.expert_mix}")
    return " ".join(parts)


def write_json_atomic(path: Path, data: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as fh:
        json.dump(data, fh, indent=2, sort_keys=False, default=_json_default)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def write_jsonl_atomic(path: Path, rows: list[dict[str, Any]]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as fh:
        for row in rows:
            fh.write(json.dumps(row, default=_json_default) + "\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    with open(path) as fh:
        return [json.loads(line) for line in fh if line.strip()]


def _json_default(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")
