"""``lerobot-matt perf experts``: run the three experts and report coverage, tracking, collisions, timings.

Example: ``lerobot-matt perf experts --map $MAPS/evaluation_map.png --episodes 20 --json``
(``$MAPS``: the paper's floor plans, if you have them).
Each ``--map`` is a map spec (``procedural-tight:SEED``, a ``.png``, ...); seeds are ``--seed + i``.
Fallbacks are counted per kind; one warning per run names the first episode with more than 1 fallback
per 100 decisions.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections import Counter
from collections.abc import Iterator
from typing import Any

import numpy as np

from lerobot_matt.cli.map_arg import MAP_HELP, map_spec_arg
from lerobot_matt.cli.output import print_result


def _env_factory(backend: str, map_spec: str, preset: str, steps: int) -> Any:
    """The gym env (``block`` collisions: a rejected move is counted, the episode goes on) or the
    bare world functions with the same preset."""
    from lerobot_matt.dataset_builders.experts.expert_episode import WorldEnv
    from lerobot_matt.envs.world import load_map

    if backend == "env":
        import gymnasium as gym

        import lerobot_matt  # noqa: F401  (registers the gym id)

        return gym.make(
            "lerobot_matt/Tracking-v0",
            map=map_spec,
            preset=preset,
            collision_mode="block",
            max_episode_steps=steps,
            disable_env_checker=True,
        )
    from lerobot_matt.envs.presets import make_params

    params = make_params(preset)
    params = dataclasses.replace(params, agent=dataclasses.replace(params.agent, collision_mode="block"))
    return WorldEnv(load_map(map_spec), params)


def summarise(stats: list[Any]) -> dict[str, Any]:
    """Aggregate the ``EpisodeStats`` of one expert."""
    vis = [v for s in stats for v in s.visible_80]
    rrt = [q for s in stats for q in s.rrt_ms]
    rrt_cpu = [q for s in stats for q in s.rrt_cpu_ms]
    search = [q for s in stats for q in s.search_cpu_ms]
    decisions = sum(s.decisions for s in stats)
    curves = np.array([s.coverage_curve for s in stats if s.coverage_curve], dtype=float) if stats else None
    return {
        "episodes": len(stats),
        "coverage_mean": float(np.mean([s.coverage for s in stats])),
        "coverage_min": float(np.min([s.coverage for s in stats])),
        "coverage_curve_mean": curves.mean(axis=0).round(4).tolist()
        if curves is not None and curves.size
        else [],
        "collisions": int(sum(s.collisions for s in stats)),
        "targets": int(sum(s.n_targets for s in stats)),
        "ever_detected": int(sum(s.ever_detected for s in stats)),
        "visible_80_mean": float(np.mean(vis)) if vis else float("nan"),
        "redetections_20": int(sum(s.redetections_20 for s in stats)),
        "mean_sum_logdet": float(np.mean([s.mean_sum_logdet for s in stats])),
        "track_fraction": float(np.mean([s.track_fraction for s in stats])),
        "decision_ms_median": float(np.median([s.decision_ms for s in stats])),
        "decision_ms_max": float(np.max([s.decision_ms for s in stats])),
        "decision_cpu_ms_median": float(np.median([s.decision_cpu_ms for s in stats])),
        "env_ms_median": float(np.median([s.env_ms for s in stats])),
        "env_cpu_ms_median": float(np.median([s.env_cpu_ms for s in stats])),
        "episode_s_median": float(np.median([s.episode_s for s in stats])),
        "episode_cpu_s_median": float(np.median([s.episode_cpu_s for s in stats])),
        "rrt_queries": len(rrt),
        "rrt_ms_median": float(np.median(rrt)) if rrt else float("nan"),
        "rrt_ms_p95": float(np.percentile(rrt, 95)) if rrt else float("nan"),
        "rrt_ms_max": float(np.max(rrt)) if rrt else float("nan"),
        "rrt_cpu_ms_median": float(np.median(rrt_cpu)) if rrt_cpu else float("nan"),
        "rrt_cpu_ms_p95": float(np.percentile(rrt_cpu, 95)) if rrt_cpu else float("nan"),
        "searches": len(search),
        "search_cpu_ms_median": float(np.median(search)) if search else float("nan"),
        "search_cpu_ms_p95": float(np.percentile(search, 95)) if search else float("nan"),
        "fallbacks": int(sum(s.fallbacks for s in stats)),
        "fallback_counts": dict(sorted(sum((Counter(s.fallback_counts) for s in stats), Counter()).items())),
        "fallbacks_per_100_decisions": 100.0 * sum(s.fallbacks for s in stats) / decisions
        if decisions
        else 0.0,
    }


_WORKER_CACHE: dict[tuple[str, str, str, str, int], tuple[Any, Any]] = {}


def _episode(job: tuple[str, str, int, int, str, str]) -> Any:
    """One episode; env and expert are cached per process (the expert builds its OMPL objects lazily)."""
    from lerobot_matt.dataset_builders.experts import make_expert
    from lerobot_matt.dataset_builders.experts.expert_episode import run_expert_episode

    map_spec, name, seed, steps, preset, backend = job
    key = (map_spec, name, preset, backend, steps)
    if key not in _WORKER_CACHE:
        _WORKER_CACHE[key] = (_env_factory(backend, map_spec, preset, steps), make_expert(name))
    env, expert = _WORKER_CACHE[key]
    return run_expert_episode(expert, env, seed, steps, map_name=map_spec)


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import multiprocessing as mp

    from tqdm import tqdm

    from lerobot_matt.dataset_builders.experts.fallback_report import FallbackReport

    names = [n.strip() for n in args.experts.split(",") if n.strip()]
    result: dict[str, Any] = {
        "maps": args.map,
        "episodes_per_map": args.episodes,
        "steps": args.steps,
        "seed": args.seed,
        "preset": args.preset,
        "backend": args.backend,
        "workers": args.workers,
        "experts": {},
        "per_map": {},
    }
    jobs = [
        (m, n, args.seed + i, args.steps, args.preset, args.backend)
        for m in args.map
        for n in names
        for i in range(args.episodes)
    ]
    report = FallbackReport()
    with tqdm(total=len(jobs), desc="perf experts", file=sys.stderr, disable=args.quiet) as bar:
        if args.workers <= 1:
            stats = []
            for job in jobs:
                stats.append(_episode(job))
                bar.update(1)
        else:
            # spawn: nothing OMPL-related is inherited; each worker builds its own planners.
            with mp.get_context("spawn").Pool(args.workers) as pool:
                stats = []
                for st in pool.imap(_episode, jobs):
                    stats.append(st)
                    bar.update(1)
    for st, job in zip(stats, jobs, strict=True):
        report.add(f"{job[1]} on {job[0]} seed {job[2]}", st.fallback_counts, st.decisions)
    result["fallback_counts"] = report.counts
    lists = ("rrt_ms", "rrt_cpu_ms", "search_cpu_ms")
    for m in args.map:
        result["per_map"][m] = {}
        for n in names:
            sel = [s for s, j in zip(stats, jobs, strict=True) if j[0] == m and j[1] == n]
            result["per_map"][m][n] = summarise(sel)
            if args.per_episode:
                result["per_map"][m][n]["episodes_detail"] = [
                    {k: v for k, v in dataclasses.asdict(s).items() if k not in lists} for s in sel
                ]
    for n in names:
        result["experts"][n] = summarise([s for s, j in zip(stats, jobs, strict=True) if j[1] == n])
    print_result(result, args.json, lambda: _lines(result))
    return 0


def _lines(result: dict[str, Any]) -> Iterator[str]:
    for name, s in result["experts"].items():
        yield (
            f"{name:12s} cov {s['coverage_mean']:.3f} (min {s['coverage_min']:.3f})  "
            f"vis80 {s['visible_80_mean']:.3f}  redet20 {s['redetections_20']}  "
            f"logdet {s['mean_sum_logdet']:.2f}  track {s['track_fraction']:.2f}  "
            f"coll {s['collisions']}  dec {s['decision_ms_median']:.2f} ms "
            f"(cpu {s['decision_cpu_ms_median']:.2f})  "
            f"rrt med {s['rrt_ms_median']:.2f} p95 {s['rrt_ms_p95']:.2f} ms  "
            f"episode {s['episode_s_median']:.2f} s (cpu {s['episode_cpu_s_median']:.2f})"
        )


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("experts", help="benchmark the three expert planners")
    p.add_argument("--map", action="append", required=True, type=map_spec_arg, help=f"{MAP_HELP}; repeat")
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--seed", type=int, default=57)
    p.add_argument("--experts", default="frontier,uncertainty,time")
    p.add_argument(
        "--preset",
        choices=("paper", "reference"),
        default="paper",
        help="env dynamics preset (the collision mode is forced to block)",
    )
    p.add_argument(
        "--backend",
        choices=("env", "world"),
        default="env",
        help="the gym env (ego maps included) or the bare world functions",
    )
    p.add_argument("--workers", type=int, default=1, help="episode processes (timings: use 1)")
    p.add_argument("--per-episode", action="store_true", help="include per-episode figures in the JSON")
    p.add_argument("--json", action="store_true")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
