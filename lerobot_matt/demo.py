"""``make demo``: the whole pipeline on embedded defaults (procedural maps), within 20 minutes on 2 cores.

Stage 1 (here): one random-walk episode of the tracking env with a rendered PNG and a JSON metrics
summary. Stages 2-5 (``lerobot_matt.demo_pipeline``): build an expert dataset, train ``matt_diff``
briefly with ``lerobot-train``, evaluate it with ``lerobot-eval`` and with ``lerobot-matt evaluate`` on
a held-out procedural map. At the end: ``index.html`` in the output folder (the video, the figures and
the results table; opens from disk) and a 5-line summary (``lerobot_matt.demo_report``).
``--env-only`` stops after stage 1.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_OUT = Path("outputs/demo")


def run_demo(out_dir: Path = DEFAULT_OUT, seed: int = 0, steps: int = 300) -> dict[str, Any]:
    """Roll out random actions for one episode (``block`` collisions so it runs ``steps`` steps) and save
    ``env_demo.png`` and ``env_demo_metrics.json``. Returns the summary.

    The actions are a persistent random walk (a random direction at 10 px/step, redrawn every 25 steps
    and after every collision): i.i.d. uniform actions would jitter in place and show almost nothing.
    """
    import gymnasium as gym
    from PIL import Image

    import lerobot_matt  # noqa: F401  (registers the env id)

    env = gym.make(
        "lerobot_matt/Tracking-v0",
        map="procedural",
        render_mode="rgb_array",
        collision_mode="block",
        max_episode_steps=steps,
    )
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    total_reward = 0.0
    n_steps = 0
    heading = rng.uniform(-math.pi, math.pi)
    while True:
        if n_steps % 25 == 0:
            heading = rng.uniform(-math.pi, math.pi)
        action = np.array([math.cos(heading), math.sin(heading)], dtype=np.float32)  # full speed
        _, reward, terminated, truncated, info = env.step(action)
        if info["collided"]:
            heading = rng.uniform(-math.pi, math.pi)
        n_steps += 1
        total_reward += float(reward)
        if terminated or truncated:
            break
    frame = env.render()
    # The TimeLimit above the env truncated the episode, so the env's metrics are asked for.
    episode = env.unwrapped.episode_metrics()  # type: ignore[attr-defined]
    occ = env.unwrapped.occupancy  # type: ignore[attr-defined]
    env.close()
    out_dir.mkdir(parents=True, exist_ok=True)
    png = out_dir / "env_demo.png"
    Image.fromarray(np.asarray(frame)).save(png)
    summary: dict[str, Any] = {
        "seed": seed,
        "map_size_wh": [occ.width, occ.height],
        "return": total_reward,
        **episode,  # success, the per-step formulas' means, explored fraction, targets found, steps
        "render": str(png),
    }
    metrics_path = out_dir / "env_demo_metrics.json"
    metrics_path.write_text(json.dumps(summary, indent=2))
    summary["metrics"] = str(metrics_path)
    return summary


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--env-only", action="store_true", help="only the env episode (stage 1)")
    parser.add_argument("--fresh", action="store_true", help="redo stages whose outputs already exist")
    args = parser.parse_args(argv)
    if not args.env_only:
        print("make demo: env episode, expert dataset, lerobot-train, lerobot-eval, lerobot-matt evaluate")
        print("(procedural maps, offline; about 10 minutes, at most 20, on 2 CPU cores)", flush=True)
    t0 = time.perf_counter()
    summary = run_demo(args.out, seed=args.seed, steps=args.steps)
    print(f"rendered frame: {summary['render']}")
    print(f"metrics summary: {summary['metrics']}")
    print(
        f"{summary['steps']} steps on a {summary['map_size_wh'][0]}x{summary['map_size_wh'][1]} px map, "
        f"{summary['targets_detected']}/{summary['n_targets']} targets detected, "
        f"explored {100 * summary['explored_fraction']:.1f} %"
    )
    if args.env_only:
        return 0
    from lerobot_matt.demo_pipeline import DemoConfig, run_pipeline
    from lerobot_matt.demo_report import build_report

    done = run_pipeline(DemoConfig(out=args.out, seed=args.seed), fresh=args.fresh)
    lines = build_report(
        args.out / "index.html",
        done.evaluations,
        done.lerobot_evals,
        figures=[("Stage 1: one random-walk episode of the env", Path(summary["render"]))],
        links=[
            ("dataset card", done.dataset / "README.md"),
            ("trained checkpoint (config)", done.checkpoint / "config.json"),
            ("stage 1 metrics", Path(summary["metrics"])),
        ],
    )
    print(f"\nmake demo finished in {(time.perf_counter() - t0) / 60:.1f} min.")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
