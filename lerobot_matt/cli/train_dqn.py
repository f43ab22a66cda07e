"""``lerobot-matt train-dqn``: train the DQN baseline and write a checkpoint the evaluator loads."""

from __future__ import annotations

import argparse
import json
import os
import sys

from lerobot_matt.baselines.dqn_config import DqnConfig
from lerobot_matt.cli.config_defaults import add_field_option, config_kwargs
from lerobot_matt.cli.map_arg import MAP_HELP, map_spec_arg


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
    add_field_option(p, "--seed", DqnConfig, "default %(default)s", type=int)
    add_field_option(
        p,
        "--preset",
        DqnConfig,
        "env preset (default %(default)s)",
        field="env_preset",
        dest="env_preset",
        choices=("paper", "reference"),
    )
    add_field_option(
        p,
        "--collision-mode",
        DqnConfig,
        "collision handling while training (default: %(default)s, see docs/baselines.md)",
        choices=("block", "freeze", "terminate"),
    )
    add_field_option(
        p,
        "--collision-penalty",
        DqnConfig,
        "subtracted from the reward on steps that hit a wall (default %(default)s: the paper's reward)",
        type=float,
    )
    for flag, kind in (
        ("--max-episode-steps", int),
        ("--buffer-size", int),
        ("--learning-starts", int),
        ("--learning-rate", float),
        ("--batch-size", int),
        ("--exploration-fraction", float),
        ("--target-update-interval", int),
    ):
        add_field_option(p, flag, DqnConfig, "default %(default)s", type=kind)
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def config_from_args(args: argparse.Namespace) -> DqnConfig:
    """The DqnConfig of parsed ``train-dqn`` arguments (ValueError names a bad field)."""
    # Every option whose dest is a DqnConfig field (--timesteps, --preset -> env_preset, ...) passes as is.
    return DqnConfig(**config_kwargs(args, DqnConfig, maps=tuple(args.maps)))


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("OMP_NUM_THREADS", str(args.threads))
    import torch

    from lerobot_matt.baselines.dqn_training import train_dqn

    torch.set_num_threads(args.threads)
    config = config_from_args(args)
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
