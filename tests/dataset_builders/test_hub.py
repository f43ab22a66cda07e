"""The push path end to end with the network calls intercepted at the huggingface_hub boundary."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import huggingface_hub
import huggingface_hub.repocard
import pytest
from huggingface_hub import HfApi
from huggingface_hub.errors import OfflineModeIsEnabled

from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.hub import HubUnavailableError, pull_dataset, push_dataset
from lerobot_matt.dataset_builders.store import STATE_DIR

from .conftest import REPO_ID, assert_same_frames


class FakeHub:
    """Records every Hub call and materialises the uploaded files in ``folder``."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.calls: list[tuple[str, dict[str, Any]]] = []
        self.uploaded: list[str] = []

    def install(self, monkeypatch: pytest.MonkeyPatch) -> None:
        hub = self

        def create_repo(self: HfApi, repo_id: str, **kw: Any) -> str:
            hub.calls.append(("create_repo", {"repo_id": repo_id, **kw}))
            return f"https://huggingface.co/datasets/{repo_id}"

        def upload_folder(self: HfApi, *, repo_id: str, folder_path: Any, **kw: Any) -> None:
            hub.calls.append(("upload_folder", {"repo_id": repo_id, "folder_path": folder_path, **kw}))
            # huggingface_hub's own file selection (patterns, default ignores), minus the network commit.
            ops = self._prepare_upload_folder_additions(
                folder_path,
                kw.get("path_in_repo") or "",
                allow_patterns=kw.get("allow_patterns"),
                ignore_patterns=kw.get("ignore_patterns"),
                repo_type=kw.get("repo_type"),
            )
            for op in ops:
                hub.uploaded.append(op.path_in_repo)
                target = hub.folder / op.path_in_repo
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(op.path_or_fileobj, target)

        def upload_file(*, path_or_fileobj: Any, path_in_repo: str, repo_id: str, **kw: Any) -> str:
            hub.calls.append(("upload_file", {"repo_id": repo_id, "path_in_repo": path_in_repo, **kw}))
            shutil.copyfile(path_or_fileobj, hub.folder / path_in_repo)
            return path_in_repo

        def record(name: str) -> Callable[..., None]:
            def fn(*args: Any, **kw: Any) -> None:
                hub.calls.append((name, kw))

            return fn

        monkeypatch.setattr(HfApi, "create_repo", create_repo)
        monkeypatch.setattr(HfApi, "upload_folder", upload_folder)
        monkeypatch.setattr(HfApi, "create_tag", record("create_tag"))
        monkeypatch.setattr(HfApi, "delete_tag", record("delete_tag"))
        monkeypatch.setattr(HfApi, "create_branch", record("create_branch"))
        monkeypatch.setattr(HfApi, "_validate_yaml", record("validate_yaml"))  # a POST to the Hub
        monkeypatch.setattr(huggingface_hub.repocard, "upload_file", upload_file)
        monkeypatch.setattr(huggingface_hub.repocard.RepoCard, "validate", record("validate_card"))


def test_push_uploads_the_dataset_and_card_and_it_loads_as_pulled(
    built: Callable[..., BuildConfig], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = built(episodes=3, max_steps=6)
    hub = FakeHub(tmp_path / "hub_repo")
    hub.install(monkeypatch)
    push_dataset(config.root, REPO_ID)

    names = [name for name, _ in hub.calls]
    assert names[0] == "create_repo" and "upload_folder" in names and "create_tag" in names
    create = hub.calls[0][1]
    assert create["repo_id"] == REPO_ID and create["repo_type"] == "dataset"
    folder_call = dict(hub.calls)["upload_folder"]
    assert Path(folder_call["folder_path"]) == config.root and folder_call["repo_type"] == "dataset"
    expected = sorted(
        p.relative_to(config.root).as_posix() for p in config.root.rglob("*") if p.is_file()
    )  # the complete folder: data, meta (with provenance), README
    assert sorted(hub.uploaded) == expected
    assert "meta/matt_build.json" in expected and "README.md" in expected
    assert not any(STATE_DIR in name for name in hub.uploaded)
    tag = dict(hub.calls)["create_tag"]
    assert tag["tag"] == "v3.0" and tag["repo_type"] == "dataset"

    card = (hub.folder / "README.md").read_text()
    for needle in ("frontier exploration", "procedural", "| frontier |", '"seed": 7', "LeRobot"):
        assert needle in card

    # "pull": LeRobotDataset(USER/NAME) resolves $HF_LEROBOT_HOME/USER/NAME before asking the Hub
    home = Path(str(tmp_path / "hf_lerobot_home"))
    monkeypatch.setattr("lerobot.datasets.dataset_metadata.HF_LEROBOT_HOME", home)
    shutil.copytree(hub.folder, home / REPO_ID)
    pulled = pull_dataset(REPO_ID)
    assert pulled.root == home / REPO_ID
    assert pulled.meta.total_episodes == 3
    assert_same_frames(config.root, pulled.root)


def test_push_offline_gives_our_error(
    built: Callable[..., BuildConfig], monkeypatch: pytest.MonkeyPatch
) -> None:
    config = built(episodes=1, max_steps=4)

    def offline(*args: Any, **kw: Any) -> None:
        raise OfflineModeIsEnabled(
            "Cannot reach https://huggingface.co/api/repos/create: offline mode is enabled."
        )

    monkeypatch.setattr(HfApi, "create_repo", offline)
    with pytest.raises(HubUnavailableError, match="not reachable") as info:
        push_dataset(config.root, REPO_ID)
    assert "--resume --push-to-hub" in str(info.value)


def test_pull_of_a_dataset_that_is_not_local_offline_gives_our_error(tmp_path: Path) -> None:
    # HF_HUB_OFFLINE=1 (tests/conftest.py): LeRobot itself raises OfflineModeIsEnabled from deep inside.
    with pytest.raises(HubUnavailableError, match="not available locally"):
        pull_dataset("nobody/not_built_here", root=tmp_path / "missing")


def test_push_refuses_an_incomplete_build(make_config: Callable[..., BuildConfig], tmp_path: Path) -> None:
    config = make_config()
    with pytest.raises(ValueError, match="not a complete"):
        push_dataset(config.root, REPO_ID)
