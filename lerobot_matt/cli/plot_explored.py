"""``lerobot-matt plot-explored``: explored fraction against the step, per method, from evaluate runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

EXAMPLE = (
    "lerobot-matt plot-explored outputs/eval_experts outputs/spread/s1 outputs/spread/s2 "
    "--out outputs/explored_over_time.png"
)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "plot-explored",
        help="explored fraction vs step per method (mean, 95 %% band) from lerobot-matt evaluate folders",
        description=f"{__doc__}\n\nReads each folder's episodes.npz, replays the poses to the explored "
        "fraction per step (checked against the recorded final value) and draws the mean per method "
        "with its 95 % interval over episodes. The runs must share map, protocol, max-steps and seeds; a "
        "method found in several runs is labelled with its folder's name. Writes the PNG and a JSON "
        f"summary next to it.\n\nexample:\n  {EXAMPLE}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("runs", nargs="+", type=Path, help="lerobot-matt evaluate output folders")
    parser.add_argument("--out", type=Path, required=True, help="the PNG to write")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_matt.evaluation.config import EvaluationInputError
    from lerobot_matt.evaluation.explored_curves import (
        explored_summary,
        format_explored_summary,
        load_run_curves,
        write_explored_curves,
    )

    if args.out.suffix.lower() != ".png":
        print(
            f"lerobot-matt plot-explored: error: --out must be a .png file, got {args.out}", file=sys.stderr
        )
        return 2
    try:
        curves, meta = load_run_curves(args.runs)
    except (FileNotFoundError, ValueError, EvaluationInputError) as exc:
        print(f"lerobot-matt plot-explored: error: {exc}", file=sys.stderr)
        return 2
    files = write_explored_curves(curves, meta, args.out)
    print(format_explored_summary(explored_summary(curves)))
    for name, path in files.items():
        print(f"{name}: {path}")
    return 0
