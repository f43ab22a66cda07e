"""The ``--push-to-hub`` step shared by the commands that write a dataset (build-dataset, merge-datasets)."""

from __future__ import annotations

import sys
from pathlib import Path


def push_or_report(prog: str, root: Path, repo_id: str, private: bool) -> int:
    """Push ``root`` as ``repo_id``; the exit code (1 with an error line naming ``prog`` when the Hub is
    unreachable)."""
    from lerobot_matt.dataset_builders.hub import HubUnavailableError, push_dataset

    try:
        push_dataset(root, repo_id, private=private or None)
    except HubUnavailableError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1
    print(f"pushed to https://huggingface.co/datasets/{repo_id}")
    return 0
