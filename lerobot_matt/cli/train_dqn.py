"""``lerobot-matt train-dqn``: train the DQN baseline and write a checkpoint the evaluator loads."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys

from lerobot_matt.baselines.dqn_config import DqnConfig
from lerobot_matt.cli.map_arg import MAP_HELP, map_spec_arg

_DEFAULTS = DqnConfig(maps=("procedural",), timesteps=1)


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "train-dqn",
        help="train the DQN baseline (stable-baselines3, 16 discrete actions, the paper's reward)",
        description=(
            "Train the DQN baseline on one env per --map (the paper trains on the four training maps) and "
            "save OUT/model.zip + OUT/dqn_checkpoint.json; evaluate with --methods dqn=OUT."
        ),
    )
    p.add_argument(
        "--map",
        dest="maps",
        nargs="+",
        required=True,
        type=map_spec_arg,
        help=f"{MAP_HELP} (one env per map)",
    )
    p.add_argument("--timesteps", type=int, required=True, help="env steps in total (over all maps)")
    p.add_argument("--out", required=True, help="output directory (must not hold a checkpoint yet)")
    p.add_argument("--seed", type=int, default=_DEFAULTS.seed)
    p.add_argument(
        "--preset", default=_DEFAULTS.env_preset, choices=("paper", "reference"), help="env preset"
    )
    p.add_argument(
        "--collision-mode",
        default=_DEFAULTS.collision_mode,
        choices=("block", "freeze", "terminate"),
        help="collision handling while training (default: block, see the README, Baselines)",
    )
    p.add_argument(
        "--collision-penalty",
        type=float,
        default=_DEFAULTS.collision_penalty,
        help="subtracted from the reward on steps that hit a wall (default 0: the paper's reward)",
    )
    p.add_argument("--max-episode-steps", type=int, default=_DEFAULTS.max_episode_steps)
    p.add_argument("--buffer-size", type=int, default=_DEFAULTS.buffer_size)
    p.add_argument("--learning-starts", type=int, default=_DEFAULTS.learning_starts)
    p.add_argument("--learning-rate", type=float, default=_DEFAULTS.learning_rate)
    p.add_argument("--batch-size", type=int, default=_DEFAULTS.batch_size)
    p.add_argument("--exploration-fraction", type=float, default=_DEFAULTS.exploration_fraction)
    p.add_argument("--target-update-interval", type=int, default=_DEFAULTS.target_update_interval)
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("OMP_NUM_THREADS", str(args.threads))
    import torch

    from lerobot_matt.baselines.dqn_training import train_dqn

    torch.set_num_threads(args.threads)
    config = dataclasses.replace(
        _DEFAULTS,
        maps=tuple(args.maps),
        timesteps=args.timesteps,
        seed=args.seed,
        env_preset=args.preset,
        collision_mode=args.collision_mode,
        collision_penalty=args.collision_penalty,
        max_episode_steps=args.max_episode_steps,
        buffer_size=args.buffer_size,
        learning_starts=args.learning_starts,
        learning_rate=args.learning_rate,
        batch_size=args.batch_size,
        exploration_fraction=args.exploration_fraction,
        target_update_interval=args.target_update_interval,
    )
    try:
        result = train_dqn(config, args.out, progress=not args.no_progress)
    except KeyboardInterrupt:
        # train_dqn has already saved the partial model (marked "interrupted") before re-raising.
        print(f"train-dqn interrupted; partial checkpoint saved in {args.out}", file=sys.stderr)
        return 130
    summary = {
        "checkpoint": str(result.checkpoint_dir),
        "timesteps": result.timesteps,
        "wall_s": round(result.wall_s, 2),
        "env_steps_per_s": round(result.env_steps_per_s, 1),
        "episodes": result.episodes,
        "mean_episode_reward": result.mean_episode_reward,
    }
    print(json.dumps(summary))
    return 0
