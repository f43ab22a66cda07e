"""Push a built dataset with LeRobot's ``push_to_hub``, pull it back, and download the shards of a
``--shard`` build for the merge, with clear errors offline."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import httpx
import huggingface_hub
from huggingface_hub.errors import HfHubHTTPError, LocalEntryNotFoundError, OfflineModeIsEnabled
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_matt.dataset_builders.card import CARD_TAGS, LICENSE, card_description
from lerobot_matt.dataset_builders.store import VIDEO_BACKEND, read_build_meta

# What a push uploads: the dataset files and the card, never the build state of an unfinished build.
PUSH_PATTERNS = ["data/*", "meta/*", "README.md"]
_UNREACHABLE = (OfflineModeIsEnabled, LocalEntryNotFoundError, httpx.TransportError, ConnectionError)


class HubUnavailableError(RuntimeError):
    """The Hugging Face Hub cannot be reached (offline mode, no network, or the request failed)."""


def push_dataset(root: Path, repo_id: str, private: bool | None = None) -> None:
    """Upload the complete dataset in ``root`` to ``repo_id`` (a dataset repository) with its card."""
    meta = read_build_meta(root)
    if meta is None or not meta.get("complete"):
        raise ValueError(
            f"{root} is not a complete lerobot-matt dataset; finish it with --resume before pushing"
        )
    dataset = LeRobotDataset(repo_id, root=root, video_backend=VIDEO_BACKEND)
    try:
        dataset.push_to_hub(
            tags=CARD_TAGS,
            license=LICENSE,
            private=private,
            allow_patterns=PUSH_PATTERNS,
            dataset_description=card_description(meta),
        )
    except _UNREACHABLE as exc:
        raise HubUnavailableError(
            f"cannot push {repo_id} to the Hugging Face Hub: it is not reachable "
            f"({type(exc).__name__}). The dataset is complete in {root}; push it later with "
            "`lerobot-matt build-dataset ... --resume --push-to-hub` or `push_dataset()` "
            "(unset HF_HUB_OFFLINE, log in with `hf auth login`)."
        ) from exc
    except HfHubHTTPError as exc:
        raise HubUnavailableError(f"the Hub refused the push of {repo_id}: {exc}") from exc


def pull_dataset(repo_id: str, root: Path | None = None, **kwargs: Any) -> LeRobotDataset:
    """``LeRobotDataset(repo_id)``: local copy (``root`` or ``$HF_LEROBOT_HOME``) first, else the Hub."""
    try:
        return LeRobotDataset(repo_id, root=root, video_backend=VIDEO_BACKEND, **kwargs)
    except _UNREACHABLE as exc:
        where = root if root is not None else f"$HF_LEROBOT_HOME/{repo_id}"
        raise HubUnavailableError(
            f"dataset {repo_id} is not available locally ({where}) and the Hugging Face Hub cannot be "
            f"reached ({type(exc).__name__}); build it with `lerobot-matt build-dataset` or go online"
        ) from exc


def fetch_shards(repo_ids: Sequence[str], download_dir: Path) -> list[Path]:
    """``snapshot_download`` every shard repository (each machine pushed its own) into
    ``download_dir/<owner>/<name>``.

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
