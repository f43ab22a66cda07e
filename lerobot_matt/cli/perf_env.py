"""``lerobot-matt perf env``: env steps per second with the full observation, single thread."""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import time
from typing import Any

import numpy as np

from lerobot_matt.cli.map_arg import MAP_HELP, map_spec_arg


def _peak_rss_mb() -> float:
    # ru_maxrss is KiB on Linux, bytes on macOS.
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / (1024 * 1024) if sys.platform == "darwin" else rss / 1024


def measure(
    map_spec: str, steps: int, repeats: int = 5, num_targets: int = 6, preset: str = "paper", seed: int = 0
) -> dict[str, Any]:
    """Median steps/s over ``repeats`` runs of ``steps`` random-action steps (resets excluded: a
    collision in ``terminate`` mode or truncation resets the env outside the timed region)."""
    import gymnasium as gym

    import lerobot_matt  # noqa: F401  (registers the env id)

    env = gym.make(
        "lerobot_matt/Tracking-v0",
        map=map_spec,
        preset=preset,
        num_targets=num_targets,
        collision_mode="block",
    )
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    env.step(np.zeros(2, dtype=np.float32))  # warm-up (and the passive env checker's first step)
    actions = rng.uniform(-10, 10, size=(steps, 2)).astype(np.float32)
    rates, cpu_rates = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for a in actions:
            env.step(a)
        rates.append(steps / (time.perf_counter() - t0))
        cpu_rates.append(steps / max(time.process_time() - c0, 1e-9))
    occ = env.unwrapped.occupancy  # type: ignore[attr-defined]
    env.close()
    return {
        "map": map_spec,
        "map_size_wh": [occ.width, occ.height],
        "num_targets": num_targets,
        "steps": steps,
        "repeats": repeats,
        "steps_per_s": statistics.median(rates),
        "steps_per_s_runs": rates,
        "ms_per_step": 1000.0 / statistics.median(rates),
        # Steps per second of process CPU time: what one free core would give on a shared, loaded machine.
        "cpu_steps_per_s": statistics.median(cpu_rates),
        "load_avg_1min": os.getloadavg()[0],
        "peak_rss_mb": _peak_rss_mb(),
    }


def _run(args: argparse.Namespace) -> int:
    result = measure(args.map, args.steps, repeats=args.repeats, num_targets=args.num_targets, seed=args.seed)
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{result['map']} {result['map_size_wh']}: {result['steps_per_s']:.0f} steps/s "
            f"({result['ms_per_step']:.3f} ms/step, median of {result['repeats']}; "
            f"{result['cpu_steps_per_s']:.0f} steps per CPU-second), "
            f"peak RSS {result['peak_rss_mb']:.0f} MB"
        )
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser("env", help="tracking env steps/s with the full observation")
    p.add_argument("--map", default="procedural:0", type=map_spec_arg, help=MAP_HELP)
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--num-targets", type=int, default=6)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run)
