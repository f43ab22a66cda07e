"""Download the shards of a ``--shard`` build from the Hub (each machine pushed its own) for the merge."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import huggingface_hub

from lerobot_matt.dataset_builders.hub import _UNREACHABLE, HubUnavailableError


def fetch_shards(repo_ids: Sequence[str], download_dir: Path) -> list[Path]:
    """``snapshot_download`` every shard repository into ``download_dir/<owner>/<name>``.

    The whole repository is fetched (not only what ``LeRobotDataset`` reads), because the merge needs
    ``meta/matt_build.json`` and ``meta/matt_episodes.jsonl`` too.
    """
    roots = []
    for repo_id in repo_ids:
        target = Path(download_dir) / repo_id
        try:
            huggingface_hub.snapshot_download(repo_id, repo_type="dataset", local_dir=target)
        except _UNREACHABLE as exc:
            raise HubUnavailableError(
                f"cannot download shard {repo_id} from the Hugging Face Hub ({type(exc).__name__}); "
                "unset HF_HUB_OFFLINE and log in, or copy the shard folders and pass --shards"
            ) from exc
        roots.append(target)
    return roots
