"""``lerobot-matt perf build``: end-to-end build throughput (env + expert + writing) per worker count."""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lerobot_matt.cli.config_defaults import add_field_option, field_default
from lerobot_matt.cli.map_arg import MAP_HELP, map_spec_arg
from lerobot_matt.cli.output import print_result

if TYPE_CHECKING:
    from lerobot_matt.dataset_builders.config import BuildConfig


def _cpu(usage: resource.struct_rusage) -> float:
    return usage.ru_utime + usage.ru_stime


def _ints(value: str) -> list[int]:
    return [int(v) for v in value.split(",") if v.strip()]


def register(subparsers: Any) -> None:
    from lerobot_matt.dataset_builders.config import SOURCES, BuildConfig

    p = subparsers.add_parser(
        "build", help="dataset build throughput (frames/s per worker) and size per frame"
    )
    p.add_argument(
        "--workers", type=_ints, default=[1, 2], help="comma-separated worker counts (default 1,2)"
    )
    p.add_argument(
        "--episodes-per-worker", type=int, default=3, help="episodes per worker per run (default 3)"
    )
    p.add_argument("--max-steps", type=int, default=300, help="steps per episode (default 300)")
    p.add_argument(
        "--maps", nargs="+", type=map_spec_arg, default=["procedural"], help=f"{MAP_HELP}; default procedural"
    )
    p.add_argument(
        "--experts", default=",".join(field_default(BuildConfig, "experts")), help="(default %(default)s)"
    )
    add_field_option(p, "--source", BuildConfig, "episode source (default %(default)s)", choices=SOURCES)
    p.add_argument(
        "--repeats", type=int, default=3, help="runs per worker count; median reported (default 3)"
    )
    add_field_option(p, "--seed", BuildConfig, "root seed (default %(default)s)", type=int)
    p.add_argument("--cores", type=int, default=os.cpu_count() or 1, help="cores for the CPU-bound ceiling")
    p.add_argument(
        "--compare-storage",
        action="store_true",
        help="instead: store the same episodes' ego maps as float32 / uint8 arrays and as PNG; compare",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def _config(args: argparse.Namespace, repo_id: str, root: Path, workers: int, seed: int) -> BuildConfig:
    """The build of one measurement: ``--episodes-per-worker`` episodes for each of ``workers``."""
    from lerobot_matt.dataset_builders.config import BuildConfig

    return BuildConfig(
        repo_id=repo_id,
        root=root,
        maps=tuple(args.maps),
        experts=tuple(e for e in args.experts.split(",") if e),
        episodes=args.episodes_per_worker * workers,
        max_steps=args.max_steps,
        workers=workers,
        seed=seed,
        source=args.source,
    )


def measure(args: argparse.Namespace) -> dict[str, Any]:
    from lerobot_matt.dataset_builders.builder import build_dataset

    runs: dict[int, list[dict[str, float]]] = {w: [] for w in args.workers}
    scratch = Path(tempfile.mkdtemp(prefix="matt_perf_build_"))
    try:
        for rep in range(args.repeats):
            for workers in args.workers:  # interleaved: every worker count sees the same machine load
                root = scratch / f"w{workers}_r{rep}"
                config = _config(args, "perf/build", root, workers=workers, seed=args.seed + rep)
                self_before = resource.getrusage(resource.RUSAGE_SELF)
                summary = build_dataset(config, progress=False)
                writer_cpu = _cpu(resource.getrusage(resource.RUSAGE_SELF)) - _cpu(self_before)
                # Measured by the workers: they are the fork server's children, not this process's.
                worker_cpu = summary.worker_cpu_seconds
                frames = max(summary.frames, 1)
                runs[workers].append(
                    {
                        "frames": summary.frames,
                        "seconds": summary.seconds,
                        "frames_per_s": summary.frames_per_s,
                        "frames_per_s_per_worker": summary.frames_per_s / workers,
                        "bytes_per_frame": summary.bytes_on_disk / frames,
                        # CPU time is much less sensitive to other jobs on the machine than wall time.
                        "worker_cpu_ms_per_frame": 1e3 * worker_cpu / frames,
                        "writer_cpu_ms_per_frame": 1e3 * writer_cpu / frames,
                    }
                )
                shutil.rmtree(root, ignore_errors=True)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    result: dict[str, Any] = {"source": args.source, "max_steps": args.max_steps, "repeats": args.repeats}
    per: dict[str, Any] = {}
    for workers, rows in runs.items():
        per[str(workers)] = {
            key: statistics.median(r[key] for r in rows)
            for key in (
                "frames_per_s",
                "frames_per_s_per_worker",
                "bytes_per_frame",
                "seconds",
                "worker_cpu_ms_per_frame",
                "writer_cpu_ms_per_frame",
            )
        } | {"runs": rows}
        cpu = per[str(workers)]
        cpu["cpu_bound_frames_per_s_per_worker"] = 1e3 / cpu["worker_cpu_ms_per_frame"]
        # Ceiling on an otherwise idle machine with `cores` cores: workers and writer share them.
        cpu["cpu_bound_frames_per_s"] = min(
            workers * 1e3 / cpu["worker_cpu_ms_per_frame"],
            1e3 / cpu["writer_cpu_ms_per_frame"],
            args.cores * 1e3 / (cpu["worker_cpu_ms_per_frame"] + cpu["writer_cpu_ms_per_frame"]),
        )
    result["workers"] = per
    if 1 in runs and len(runs) > 1:
        base = per["1"]["frames_per_s"]
        result["scaling"] = {w: per[w]["frames_per_s"] / base for w in per if w != "1"}
    return result


def compare_storage(args: argparse.Namespace) -> dict[str, Any]:
    from lerobot_matt.dataset_builders.episode_source import ExpertEpisodeSource
    from lerobot_matt.dataset_builders.plan import make_plan
    from lerobot_matt.dataset_builders.storage_compare import compare
    from lerobot_matt.dataset_builders.synthetic import synthetic_episode

    config = _config(args, "perf/storage", Path(tempfile.gettempdir()) / "unused", workers=1, seed=args.seed)
    plan = make_plan(config)
    if args.source == "env":
        source = ExpertEpisodeSource(config)
        records = [source.generate(spec) for spec in plan]
    else:
        records = [synthetic_episode(spec, 6) for spec in plan]
    return {"source": args.source, **compare(records)}


def run(args: argparse.Namespace) -> int:
    if args.compare_storage:
        result = compare_storage(args)
        print(json.dumps(result, indent=2))
        return 0
    result = measure(args)
    print_result(result, args.json, lambda: _lines(result))
    return 0


def _lines(result: dict[str, Any]) -> Iterator[str]:
    for workers, row in result["workers"].items():
        yield (
            f"{workers} worker(s): {row['frames_per_s']:.0f} frames/s "
            f"({row['frames_per_s_per_worker']:.0f} per worker), "
            f"{row['bytes_per_frame'] / 1e3:.2f} KB/frame; CPU ms/frame: worker "
            f"{row['worker_cpu_ms_per_frame']:.2f}, writer {row['writer_cpu_ms_per_frame']:.2f}; "
            f"CPU-bound ceiling {row['cpu_bound_frames_per_s']:.0f} frames/s"
        )
    for workers, ratio in result.get("scaling", {}).items():
        yield f"scaling 1 -> {workers} workers: x{ratio:.2f}"
