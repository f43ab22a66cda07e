"""``lerobot-matt merge-results``: one report from ``lerobot-matt evaluate`` runs over disjoint seeds."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from lerobot_matt.cli.output import print_evaluation_report


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "merge-results",
        help="merge evaluate runs over disjoint --seeds (one per machine) into the same tables and figures",
        description=__doc__,
    )
    p.add_argument("runs", nargs="+", type=Path, help="the runs' --out directories, in seed order")
    p.add_argument("--out", type=Path, required=True, help="output directory of the merged report")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_matt.evaluation.merge_results import merge_runs

    return print_evaluation_report("merge-results", args.out, lambda: merge_runs(args.runs, args.out))
