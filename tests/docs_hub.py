"""A local folder as the Hugging Face Hub, installed at the ``huggingface_hub`` boundary.

Uploads land in ``folder/<repo_id>/`` through huggingface_hub's own file selection (allow/ignore
patterns, default ignores), minus the network commit; ``snapshot_download`` copies such a repository
back. Any other call that would reach the network is recorded and answered locally.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import huggingface_hub
import huggingface_hub.repocard
import pytest
from huggingface_hub import HfApi


class LocalHub:
    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.calls: list[tuple[str, str]] = []  # (call, repo_id)

    def repo(self, repo_id: str) -> Path:
        return self.folder / repo_id

    def install(self, monkeypatch: pytest.MonkeyPatch) -> None:
        hub = self

        def create_repo(self: HfApi, repo_id: str, **kw: Any) -> str:
            hub.calls.append(("create_repo", repo_id))
            hub.repo(repo_id).mkdir(parents=True, exist_ok=True)
            return f"https://huggingface.co/datasets/{repo_id}"

        def upload_folder(self: HfApi, *, repo_id: str, folder_path: Any, **kw: Any) -> None:
            hub.calls.append(("upload_folder", repo_id))
            ops = self._prepare_upload_folder_additions(
                folder_path,
                kw.get("path_in_repo") or "",
                allow_patterns=kw.get("allow_patterns"),
                ignore_patterns=kw.get("ignore_patterns"),
                repo_type=kw.get("repo_type"),
            )
            for op in ops:
                target = hub.repo(repo_id) / op.path_in_repo
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(str(op.path_or_fileobj), target)  # a local file: upload_folder's case

        def upload_file(*, path_or_fileobj: Any, path_in_repo: str, repo_id: str, **kw: Any) -> str:
            hub.calls.append(("upload_file", repo_id))
            target = hub.repo(repo_id) / path_in_repo
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path_or_fileobj, target)
            return path_in_repo

        def snapshot_download(repo_id: str, *, repo_type: str, local_dir: Path, **kw: Any) -> str:
            hub.calls.append(("snapshot_download", repo_id))
            if repo_type != "dataset" or not hub.repo(repo_id).is_dir():
                raise FileNotFoundError(f"no {repo_type} repository {repo_id} on the local Hub")
            shutil.copytree(hub.repo(repo_id), local_dir, dirs_exist_ok=True)
            return str(local_dir)

        def record(name: str) -> Callable[..., None]:
            def fn(*args: Any, **kw: Any) -> None:
                hub.calls.append((name, str(kw.get("repo_id", ""))))

            return fn

        monkeypatch.setattr(HfApi, "create_repo", create_repo)
        monkeypatch.setattr(HfApi, "upload_folder", upload_folder)
        for name in ("create_tag", "delete_tag", "create_branch", "_validate_yaml"):
            monkeypatch.setattr(HfApi, name, record(name))
        monkeypatch.setattr(huggingface_hub.repocard, "upload_file", upload_file)
        monkeypatch.setattr(huggingface_hub.repocard.RepoCard, "validate", record("validate_card"))
        monkeypatch.setattr(huggingface_hub, "snapshot_download", snapshot_download)
