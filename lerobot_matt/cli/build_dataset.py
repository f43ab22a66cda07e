"""``lerobot-matt build-dataset``: expert rollouts as a LeRobotDataset v3 (optionally pushed to the Hub)."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any

from lerobot_matt.cli.config_defaults import add_field_option, config_kwargs, field_default
from lerobot_matt.cli.map_arg import MAP_HELP, map_spec_arg
from lerobot_matt.dataset_builders.config import SOURCES, BuildConfig
from lerobot_matt.dataset_builders.dagger import DaggerConfig
from lerobot_matt.dataset_builders.perturbation import PerturbationConfig


def _experts(value: str) -> tuple[str, ...]:
    return tuple(part.strip() for part in value.split(",") if part.strip())


def _shard(value: str) -> str:
    from lerobot_matt.dataset_builders.shard import Shard

    try:
        return str(Shard.parse(value))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "build-dataset",
        help="collect expert demonstrations as a LeRobotDataset v3",
        description="Roll out the expert planners in lerobot_matt/Tracking-v0 and write the episodes as a "
        "LeRobotDataset v3 (resumable after Ctrl-C or kill -9 with --resume).",
    )
    p.add_argument("--repo-id", required=True, help="USER/NAME of the dataset")
    p.add_argument(
        "--root", required=True, type=Path, help="local dataset folder (must not exist unless --resume)"
    )
    p.add_argument(
        "--maps",
        nargs="+",
        required=True,
        type=map_spec_arg,
        help=f"{MAP_HELP}; procedural mixes tight and roomy plans (episodes cycle through the maps)",
    )
    experts = field_default(BuildConfig, "experts")
    p.add_argument(
        "--experts",
        type=_experts,
        default=experts,
        help=f"comma-separated expert names (default: {','.join(experts)})",
    )
    p.add_argument("--episodes", type=int, required=True, help="number of episodes")
    add_field_option(p, "--max-steps", BuildConfig, "steps per episode (default %(default)s)", type=int)
    add_field_option(p, "--workers", BuildConfig, "worker processes (default %(default)s)", type=int)
    add_field_option(
        p, "--seed", BuildConfig, "root seed of the episode plan (default %(default)s)", type=int
    )
    p.add_argument("--resume", action="store_true", help="continue an interrupted build in --root")
    p.add_argument(
        "--shard",
        type=_shard,
        default=None,
        metavar="I/N",
        help="build only shard I (0-based) of N of the episode plan, same seeds as the full build; "
        "merge the N shards with `lerobot-matt merge-datasets` (docs/scaling.md)",
    )
    p.add_argument("--push-to-hub", action="store_true", help="push the finished dataset to the Hub")
    p.add_argument("--private", action="store_true", help="with --push-to-hub: create a private repository")
    add_field_option(
        p, "--checkpoint-every", BuildConfig, "episodes between commits (default %(default)s)", type=int
    )
    add_field_option(p, "--source", BuildConfig, argparse.SUPPRESS, choices=SOURCES)
    add_field_option(
        p,
        "--env-kwargs",
        BuildConfig,
        'JSON object of extra gymnasium.make arguments, e.g. \'{"preset": "reference"}\'',
        type=json.loads,
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _perturbation_arguments(p)
    dagger = p.add_argument_group(
        "DAgger data (a trained policy drives, the experts label every state it visits; docs/policy.md)"
    )
    add_field_option(
        dagger,
        "--dagger-policy",
        DaggerConfig,
        "pretrained_model folder of the matt_diff / matt_bc policy that drives",
        field="policy",
    )
    add_field_option(
        dagger,
        "--dagger-expert-mix",
        DaggerConfig,
        "probability per step that the expert's action is executed instead (DAgger beta; "
        "default %(default)s)",
        field="expert_mix",
        type=float,
    )
    p.set_defaults(func=run)


def _perturbation_arguments(p: argparse.ArgumentParser) -> None:
    from dataclasses import fields

    from lerobot_matt.dataset_builders.perturbation import RECOVERY, PerturbationConfig

    group = p.add_argument_group(
        "recovery data (DART action noise, near-wall starts; docs/dataset.md)",
        "--recovery sets the recommended values "
        + ", ".join(f"{f.name}={getattr(RECOVERY, f.name)}" for f in fields(RECOVERY))
        + "; a flag given with it overrides that value",
    )
    group.add_argument("--recovery", action="store_true", help="recommended recovery-data settings")
    for f in fields(PerturbationConfig):
        group.add_argument(
            "--" + f.name.replace("_", "-"),
            type=float,
            default=None,
            help=f"default {f.default} ({'--recovery: ' + str(getattr(RECOVERY, f.name))})",
        )


def perturbation_from_args(args: argparse.Namespace) -> PerturbationConfig:
    """The build's PerturbationConfig: the dataclass defaults (or --recovery's), then explicit flags."""
    from dataclasses import fields, replace

    from lerobot_matt.dataset_builders.perturbation import RECOVERY, PerturbationConfig

    base = RECOVERY if args.recovery else PerturbationConfig()
    given = {f.name: getattr(args, f.name) for f in fields(base) if getattr(args, f.name) is not None}
    return replace(base, **given)


def config_from_args(args: argparse.Namespace) -> BuildConfig:
    """The BuildConfig of parsed ``build-dataset`` arguments (ValueError names a bad field)."""
    # Every option whose dest is a BuildConfig field (--repo-id, --max-steps, --shard, ...) passes as is.
    return BuildConfig(
        **config_kwargs(
            args,
            BuildConfig,
            perturbation=perturbation_from_args(args),
            dagger=DaggerConfig(policy=args.dagger_policy, expert_mix=args.dagger_expert_mix),
        )
    )


def run(args: argparse.Namespace) -> int:
    from lerobot_matt.cli.hub_push import push_or_report
    from lerobot_matt.dataset_builders.builder import BuildInterrupted, build_dataset
    from lerobot_matt.dataset_builders.store import BuildStateError

    logging.basicConfig(level=logging.WARNING)
    try:
        config = config_from_args(args)
    except ValueError as exc:
        print(f"lerobot-matt build-dataset: error: {exc}", file=sys.stderr)
        return 2
    try:
        summary = build_dataset(config, progress=not args.no_progress)
    except BuildStateError as exc:
        print(f"lerobot-matt build-dataset: error: {exc}", file=sys.stderr)
        return 2
    except BuildInterrupted as exc:
        print(f"\nlerobot-matt build-dataset: {exc}", file=sys.stderr)
        return 130
    print(summary.format())
    if args.push_to_hub:
        return push_or_report("lerobot-matt build-dataset", config.root, config.repo_id, args.private)
    return 0
