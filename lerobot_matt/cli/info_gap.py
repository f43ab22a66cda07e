"""``lerobot-matt info-gap``: how often each expert's goal lies outside the policy's ego map, how far."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from lerobot_matt.cli.map_arg import MAP_HELP, map_spec_arg

if TYPE_CHECKING:
    from lerobot_matt.evaluation.info_gap import InfoGapConfig

EXAMPLE = (
    "lerobot-matt info-gap --maps $MAPS/evaluation_map.png --seeds 57-76 --protocol reference "
    "--max-steps 1000 --out outputs/info_gap/evaluation_map"
)


def register(subparsers: argparse._SubParsersAction) -> None:
    from lerobot_matt.cli.config_defaults import add_field_option, field_default
    from lerobot_matt.evaluation.config import PROTOCOLS
    from lerobot_matt.evaluation.info_gap import InfoGapConfig

    parser = subparsers.add_parser(
        "info-gap",
        help="share of expert decisions whose goal lies outside the policy's ego map, goal distances",
        description=f"{__doc__}\n\nPer expert x map family x decision kind (explore / track): the share "
        "of decisions whose goal is outside the ego map with its 95 % interval over episodes, the "
        "agent -> goal distance and the goal's extent in the ego frame. Writes info_gap.json and "
        f"info_gap.md to --out.\n\nexample ($MAPS: the paper's floor plans, if you have them):\n  {EXAMPLE}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--maps",
        nargs="+",
        required=True,
        type=map_spec_arg,
        help=f"{MAP_HELP}; a bare FAMILY draws a new plan per seed; every map runs every seed",
    )
    parser.add_argument("--seeds", required=True, help="e.g. 57-76 or 1,2,3")
    experts = field_default(InfoGapConfig, "experts")
    parser.add_argument(
        "--experts", default=",".join(experts), help="comma-separated expert names (default %(default)s)"
    )
    options: tuple[tuple[str, str, str, dict[str, object]], ...] = (
        ("--protocol", "protocol", "env preset, as evaluate --protocol", {"choices": PROTOCOLS}),
        ("--max-steps", "max_steps", "env steps per episode", {"type": int}),
        ("--workers", "workers", "parallel worker processes", {"type": int}),
        ("--out", "out_dir", "output directory", {"type": Path}),
    )
    for flag, name, text, kwargs in options:
        add_field_option(parser, flag, InfoGapConfig, f"{text} (default %(default)s)", field=name, **kwargs)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def build_config(args: argparse.Namespace) -> InfoGapConfig:
    from lerobot_matt.evaluation.config import parse_seeds
    from lerobot_matt.evaluation.info_gap import InfoGapConfig

    return InfoGapConfig(
        maps=tuple(args.maps),
        seeds=parse_seeds(args.seeds),
        experts=tuple(e.strip() for e in args.experts.split(",") if e.strip()),
        protocol=args.protocol,
        max_steps=args.max_steps,
        workers=args.workers,
        out_dir=args.out,
        progress=not args.no_progress,
    )


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from lerobot_matt.evaluation.config import EvaluationInputError
    from lerobot_matt.evaluation.info_gap import run_info_gap
    from lerobot_matt.evaluation.info_gap_summary import format_gap_table, summarize_goals, write_info_gap

    try:
        cfg = build_config(args)
        episodes = run_info_gap(cfg)
    except EvaluationInputError as exc:
        print(f"lerobot-matt info-gap: error: {exc}", file=sys.stderr)
        return 2
    rows = summarize_goals(episodes)
    files = write_info_gap(cfg.out_dir, cfg, episodes, rows)
    print(format_gap_table(rows))
    for name, path in files.items():
        print(f"{name}: {path}")
    return 0
