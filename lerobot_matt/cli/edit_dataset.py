"""``lerobot-matt edit-dataset``: LeRobot's ``lerobot-edit-dataset`` (same arguments) made to work on our
datasets; see ``lerobot_matt.dataset_builders.edit_dataset`` for what it fixes and restores."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "edit-dataset",
        help="lerobot-edit-dataset (delete_episodes, split, merge, recompute_stats, ...) on our datasets",
        description=__doc__,
        epilog="example: lerobot-matt edit-dataset --repo_id local/matt_demo --root outputs/demo/dataset "
        "--new_repo_id local/matt_demo_del --new_root /tmp/del --operation.type delete_episodes "
        '--operation.episode_indices "[0]"',
        # Every argument, --options included, belongs to LeRobot's parser: with "+" as this parser's
        # prefix, argparse passes them through as positionals (the help is "+h").
        prefix_chars="+",
    )
    parser.add_argument("lerobot_args", nargs=argparse.REMAINDER, help="arguments of lerobot-edit-dataset")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lerobot.utils.utils import init_logging

    from lerobot_matt.dataset_builders.edit_dataset import edit_dataset

    init_logging()
    for res in edit_dataset(args.lerobot_args):
        print(f"{res.operation}: {res.repo_id} in {res.root} (stats and provenance restored)")
    return 0
