"""``lerobot-matt evaluate``: compare methods on the same episodes; tables, CSV/JSON and the figures."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import TYPE_CHECKING

from lerobot_matt.cli.map_arg import MAP_HELP, map_spec_arg
from lerobot_matt.cli.output import print_evaluation_report

if TYPE_CHECKING:
    from lerobot_matt.evaluation.config import EvaluateConfig

EXAMPLE = (
    "lerobot-matt evaluate --map $MAPS/evaluation_map.png --episodes 20 --seeds 57-76 "
    "--methods matt_diff=CKPT,bc=CKPT,dqn=DQN_DIR,frontier,uncertainty,time,stationary,never_detect "
    "--protocol reference --max-steps 1000 --workers 2 --out outputs/eval"
)
EXAMPLE_NOTE = "$MAPS: the paper's floor plans, if you have them"


def register(subparsers: argparse._SubParsersAction) -> None:
    from lerobot_matt.cli.config_defaults import add_field_option
    from lerobot_matt.evaluation.config import PROTOCOLS, EvaluateConfig
    from lerobot_matt.evaluation.methods import method_kinds

    kinds = method_kinds()
    listing = "\n".join(
        f"  {k.name + ('=CKPT' if k.needs_checkpoint else ''):<22} {k.description}" for k in kinds.values()
    )
    parser = subparsers.add_parser(
        "evaluate",
        help="evaluate methods on the same episodes (paper Table, behaviour metrics, figures)",
        description=f"{__doc__}\n\nmethods:\n{listing}\n\nexample ({EXAMPLE_NOTE}):\n  {EXAMPLE}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--map", required=True, type=map_spec_arg, help=f"{MAP_HELP} (one fixed map: FAMILY needs :SEED)"
    )
    parser.add_argument(
        "--methods",
        required=True,
        help="comma-separated; learned ones as name=CHECKPOINT (see the list above)",
    )
    parser.add_argument("--seeds", default=None, help="e.g. 57-76 or 1,2,3 (default: 57.. for --episodes)")
    parser.add_argument("--episodes", type=int, default=None, help="number of episodes (default: all seeds)")

    options: tuple[tuple[str, str, str, dict[str, object]], ...] = (
        ("--protocol", "protocol", "evaluation protocol", {"choices": PROTOCOLS}),
        ("--max-steps", "max_steps", "env steps per episode", {"type": int}),
        ("--workers", "workers", "parallel worker processes", {"type": int}),
        ("--out", "out_dir", "output directory", {"type": Path}),
        ("--plot-episode", "plot_episode", "episode index drawn in the figures", {"type": int}),
        ("--snapshots", "n_snapshots", "trajectory snapshots per method", {"type": int}),
        ("--device", "device", "torch device of the learned policies", {}),
        (
            "--sampling-seed",
            "sampling_seed",
            "the methods' own randomness on the same episodes",
            {"type": int},
        ),
    )
    for flag, name, text, kwargs in options:
        add_field_option(parser, flag, EvaluateConfig, f"{text} (default %(default)s)", field=name, **kwargs)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def build_config(args: argparse.Namespace) -> EvaluateConfig:
    from lerobot_matt.envs.presets import REFERENCE_EVAL_SEEDS
    from lerobot_matt.evaluation.config import (
        EvaluateConfig,
        EvaluationInputError,
        parse_methods,
        parse_seeds,
    )

    if args.seeds is not None:
        seeds = parse_seeds(args.seeds)
        if args.episodes is not None:
            if args.episodes > len(seeds):
                raise EvaluationInputError(
                    f"--episodes {args.episodes} exceeds the {len(seeds)} seeds of --seeds"
                )
            seeds = seeds[: args.episodes]
    else:
        # The released evaluation's seeds, extended past its last one when --episodes asks for more.
        n = len(REFERENCE_EVAL_SEEDS) if args.episodes is None else args.episodes
        if n < 1:
            raise EvaluationInputError(f"--episodes must be >= 1, got {n}")
        first = REFERENCE_EVAL_SEEDS[0]
        seeds = tuple(range(first, first + n))
    return EvaluateConfig(
        map_spec=args.map,
        methods=parse_methods(args.methods),
        seeds=seeds,
        protocol=args.protocol,
        max_steps=args.max_steps,
        workers=args.workers,
        out_dir=args.out,
        plot_episode=args.plot_episode,
        n_snapshots=args.snapshots,
        device=args.device,
        progress=not args.no_progress,
        sampling_seed=args.sampling_seed,
    )


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from lerobot_matt.evaluation.runner import evaluate

    return print_evaluation_report("evaluate", args.out, lambda: evaluate(build_config(args)))
