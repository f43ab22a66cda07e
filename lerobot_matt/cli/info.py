"""``lerobot-matt info``: episodes, frames, features, experts, maps, noise settings and provenance of a
built dataset (see ``lerobot_matt.dataset_builders.summary``)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "info", help="summary of a built dataset (experts, maps, noise, provenance)"
    )
    parser.add_argument("--root", required=True, type=Path, help="dataset folder (build-dataset --root)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_matt.dataset_builders.summary import summary_lines

    print("\n".join(summary_lines(args.root)))
    return 0
