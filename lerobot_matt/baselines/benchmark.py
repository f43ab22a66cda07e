"""Benchmarks of the baselines (one torch thread): BC parameters and ms per action, DQN env steps/s.

``python -m lerobot_matt.baselines.benchmark [--map SPEC] [--runs 5] [--bc-steps 40] [--dqn-steps 1500]``
prints one JSON object. Every figure is the median over ``--runs`` runs; the DQN training rate is
reported next to the rate of the same wrapped env stepped with random actions in the same process, so
the ratio is the cost of learning.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


def _env_observations(map_spec: str, n: int, seed: int) -> list[dict[str, np.ndarray]]:
    import gymnasium as gym

    from lerobot_matt._registration import GYM_ID, register_gym

    register_gym()
    env = gym.make(GYM_ID, map=map_spec, preset="paper", collision_mode="block")
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    while len(out) < n:
        obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, size=2).astype(np.float32))
        out.append(obs)
        if term or trunc:
            obs, _ = env.reset()
    return out


def bench_bc(map_spec: str, runs: int, steps: int) -> dict[str, Any]:
    """ms per env step of the cpu-preset BC (preprocessor + select_action + postprocessor)."""
    import torch
    from lerobot.configs import FeatureType, PolicyFeature
    from lerobot.envs.utils import preprocess_observation
    from lerobot.utils.constants import ACTION

    from lerobot_matt.policies.matt_bc.configuration_matt_bc import MattBcConfig
    from lerobot_matt.policies.matt_bc.modeling_matt_bc import MattBcPolicy
    from lerobot_matt.policies.matt_bc.processor_matt_bc import make_matt_bc_pre_post_processors

    observations = _env_observations(map_spec, steps, seed=0)
    batches = [preprocess_observation({k: np.asarray(v)[None] for k, v in o.items()}) for o in observations]
    features = {k: PolicyFeature(FeatureType.STATE, tuple(v.shape[1:])) for k, v in batches[0].items()}
    cfg = MattBcConfig(
        input_features=features,
        output_features={ACTION: PolicyFeature(FeatureType.ACTION, (2,))},
        device="cpu",
    )
    stats = {ACTION: {"min": torch.full((2,), -10.0), "max": torch.full((2,), 10.0)}}
    pre, post = make_matt_bc_pre_post_processors(cfg, dataset_stats=stats)
    torch.manual_seed(0)
    policy = MattBcPolicy(cfg).eval()
    per_step: list[float] = []
    for _ in range(runs):
        policy.reset()
        times = []
        with torch.inference_mode():
            for batch in batches:
                t0 = time.perf_counter()
                post(policy.select_action(pre(dict(batch))))
                times.append(time.perf_counter() - t0)
        per_step.append(1e3 * statistics.fmean(times[1:]))  # the first call also warms up
    return {
        "bc_params": sum(p.numel() for p in policy.parameters()),
        "bc_n_obs_steps": cfg.n_obs_steps,
        "bc_n_action_steps": cfg.n_action_steps,
        "bc_ms_per_action_median": statistics.median(per_step),
        "bc_ms_per_action_runs": per_step,
    }


def bench_dqn(map_spec: str, runs: int, steps: int) -> dict[str, Any]:
    """Env steps/s while training the default DQN, and of the same env with random actions."""
    from lerobot_matt.baselines.dqn_config import DqnConfig
    from lerobot_matt.baselines.dqn_env import make_dqn_env
    from lerobot_matt.baselines.dqn_training import train_dqn

    config = DqnConfig(maps=(map_spec,), timesteps=steps, learning_starts=min(500, steps // 3))
    train_rates, env_rates = [], []
    for run in range(runs):
        env = make_dqn_env(config, map_spec)
        env.reset(seed=run)
        rng = np.random.default_rng(run)
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(int(rng.integers(16)))
            if term or trunc:
                env.reset()
        env_rates.append(steps / (time.perf_counter() - t0))
        with tempfile.TemporaryDirectory() as tmp:
            result = train_dqn(
                DqnConfig.from_dict({**config.to_dict(), "seed": run}), Path(tmp) / "ckpt", progress=False
            )
        train_rates.append(result.env_steps_per_s)
    return {
        "dqn_train_env_steps_per_s_median": statistics.median(train_rates),
        "dqn_random_env_steps_per_s_median": statistics.median(env_rates),
        "dqn_train_over_random_ratio": statistics.median(
            [t / e for t, e in zip(train_rates, env_rates, strict=True)]
        ),
        "dqn_train_env_steps_per_s_runs": train_rates,
        "dqn_steps_per_run": steps,
        "dqn_learning_starts": config.learning_starts,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map", default="procedural:3", help="map spec of the env (default procedural:3)")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--bc-steps", type=int, default=40)
    parser.add_argument("--dqn-steps", type=int, default=1500)
    parser.add_argument("--skip-dqn", action="store_true")
    args = parser.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    report: dict[str, Any] = {"map": args.map, "torch_threads": torch.get_num_threads()}
    report.update(bench_bc(args.map, args.runs, args.bc_steps))
    if not args.skip_dqn:
        report.update(bench_dqn(args.map, args.runs, args.dqn_steps))
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
