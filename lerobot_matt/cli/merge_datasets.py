"""``lerobot-matt merge-datasets``: merge the shards of a ``build-dataset --shard I/N`` build into one
dataset with LeRobot's aggregation (local folders, or shard repositories on the Hub)."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "merge-datasets",
        help="merge the shards of a --shard build (LeRobot's aggregate_datasets)",
        description=__doc__,
    )
    p.add_argument("--repo-id", required=True, help="USER/NAME of the merged dataset")
    p.add_argument("--root", required=True, type=Path, help="folder of the merged dataset (must not exist)")
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--shards", nargs="+", type=Path, help="the N shard folders, any order")
    source.add_argument("--from-hub", nargs="+", metavar="REPO_ID", help="the N shard repositories")
    p.add_argument(
        "--download-dir",
        type=Path,
        default=None,
        help="with --from-hub: where the shards are downloaded (default: ROOT.shards)",
    )
    p.add_argument("--push-to-hub", action="store_true", help="push the merged dataset to --repo-id")
    p.add_argument("--private", action="store_true", help="with --push-to-hub: a private repository")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_matt.cli.hub_push import push_or_report
    from lerobot_matt.dataset_builders.hub import HubUnavailableError, fetch_shards
    from lerobot_matt.dataset_builders.merge_datasets import MergeError, merge_shards

    logging.basicConfig(level=logging.WARNING)
    try:
        if args.from_hub:
            download = args.download_dir or args.root.with_name(args.root.name + ".shards")
            roots = fetch_shards(args.from_hub, download)
        else:
            roots = list(args.shards)
        summary = merge_shards(roots, args.repo_id, args.root)
    except MergeError as exc:
        print(f"lerobot-matt merge-datasets: error: {exc}", file=sys.stderr)
        return 2
    except HubUnavailableError as exc:
        print(f"lerobot-matt merge-datasets: error: {exc}", file=sys.stderr)
        return 1
    print(summary.format())
    if args.push_to_hub:
        return push_or_report("lerobot-matt merge-datasets", args.root, args.repo_id, args.private)
    return 0
