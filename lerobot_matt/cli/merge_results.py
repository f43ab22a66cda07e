"""``lerobot-matt merge-results``: one report from ``lerobot-matt evaluate`` runs over disjoint seeds."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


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
    from lerobot_matt.evaluation.config import EvaluationInputError
    from lerobot_matt.evaluation.merge import merge_runs

    try:
        out = merge_runs(args.runs, args.out)
    except EvaluationInputError as exc:
        print(f"lerobot-matt merge-results: error: {exc}", file=sys.stderr)
        return 2
    print((args.out / "results.md").read_text(encoding="utf-8"))
    for name, path in out.files.items():
        print(f"{name}: {path}")
    return 0
