"""``lerobot-matt view``: one episode of a built dataset in rerun (the ego-map channels as images, the
agent path, the beliefs with 2-sigma ellipses and the true targets over time), or as a PNG figure.

Needs the ``viz`` extra (``pip install 'lerobot_policy_matt_diff[viz]'``) for rerun; ``--png`` alone
needs only matplotlib."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "view", help="one dataset episode in rerun (or as a PNG): ego map, path, beliefs, true targets"
    )
    parser.add_argument("--root", required=True, type=Path, help="dataset folder (build-dataset --root)")
    parser.add_argument("--episode-index", type=int, default=0, help="episode to show (default 0)")
    parser.add_argument("--repo-id", default="local/dataset", help="repo id for LeRobot's reader")
    parser.add_argument(
        "--save", type=Path, default=None, help="write an .rrd file instead of spawning a viewer"
    )
    parser.add_argument("--png", type=Path, default=None, help="also render --frame to this PNG (matplotlib)")
    parser.add_argument("--frame", type=int, default=-1, help="frame of --png (default: the last)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_matt.dataset_view.episode import load_episode

    view = load_episode(args.root, args.episode_index, args.repo_id)
    if args.png is not None:
        from lerobot_matt.dataset_view.figure import save_figure

        print(f"wrote {save_figure(view, args.frame, args.png)}")
        if args.save is None:
            return 0
    try:
        import rerun  # noqa: F401
    except ImportError as exc:
        raise SystemExit(
            "lerobot-matt view needs rerun-sdk: pip install 'lerobot_policy_matt_diff[viz]'"
        ) from exc
    from lerobot_matt.dataset_view.rerun_log import log_episode

    log_episode(view, save=args.save, spawn=args.save is None)
    if args.save is not None:
        print(f"wrote {args.save} ({view.length} frames; open it with: rerun {args.save})")
    return 0
