"""The dataset folder as a sequence of committed checkpoints, so that a build survives kill -9.

LeRobot's writer keeps its parquet files open until ``finalize()`` (their footers are written last), and
rewrites ``meta/info.json`` / ``meta/stats.json`` after every episode, so a killed build leaves files that
cannot be read. The store therefore commits every ``checkpoint_every`` episodes:

1. ``finalize()`` closes every parquet file; LeRobot's ``resume()`` later appends to *new* files, so a
   committed file is never written again;
2. the small mutable metadata files are copied into ``.matt_build/checkpoint`` together with
   ``state.json`` (committed episode count, the list and sizes of the committed parquet files), and the
   checkpoint folder is swapped in with ``os.replace``; this is the commit point.

Reopening (``--resume``) rolls the folder back to the last commit: parquet files that are not in the
manifest are deleted, the metadata files are restored, and writing resumes with ``LeRobotDataset.resume``.
Episodes after the last commit are regenerated; the plan makes them identical. When the build completes
``.matt_build`` is removed and ``meta/matt_build.json`` records ``"complete": true``.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import shutil
import signal
import threading
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_matt.compat.fast_write import fast_save_episode
from lerobot_matt.dataset_builders.build_totals import build_totals
from lerobot_matt.dataset_builders.card import write_card
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.dataset_episode import DatasetEpisode
from lerobot_matt.dataset_builders.features import FPS
from lerobot_matt.dataset_builders.journal import prune_journal
from lerobot_matt.dataset_builders.norm_stats import fix_stats
from lerobot_matt.dataset_builders.provenance import (
    BUILD_META,
    EPISODES_META,
    read_jsonl,
    write_json_atomic,
    write_jsonl_atomic,
)

logger = logging.getLogger(__name__)

STATE_DIR = ".matt_build"
JOURNAL = "journal"
_CHECKPOINT = "checkpoint"
_STATE = "state.json"
# Files LeRobot rewrites in place; everything else it writes is a new parquet file.
_MUTABLE = (
    Path("meta/info.json"),
    Path("meta/stats.json"),
    Path("meta/tasks.parquet"),
    BUILD_META,
    EPISODES_META,
)
_APPEND_ONLY = ("data", "meta/episodes")
ROBOT_TYPE = "matt_tracking_agent"
# No video features: naming the backend skips LeRobot's torchcodec probe (a long traceback on this box).
VIDEO_BACKEND = "pyav"


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold Ctrl-C until the block ends: an episode is either fully written or not started, so the
    commit that follows an interruption never sees half an episode."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: received.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if received:
        raise KeyboardInterrupt


def journal_dir(root: Path) -> Path:
    return root / STATE_DIR / JOURNAL


class BuildStateError(RuntimeError):
    """The folder cannot be built into (exists without --resume, other recipe, damaged state)."""


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _append_only_files(root: Path) -> dict[str, int]:
    files: dict[str, int] = {}
    for sub in _APPEND_ONLY:
        base = root / sub
        if base.is_dir():
            for path in sorted(base.rglob("*.parquet")):
                files[path.relative_to(root).as_posix()] = path.stat().st_size
    return files


def read_build_meta(root: Path) -> dict[str, Any] | None:
    path = root / BUILD_META
    if not path.is_file():
        return None
    with open(path) as fh:
        data: dict[str, Any] = json.load(fh)
    return data


class DatasetStore:
    """Single writer of one dataset folder. Use :meth:`create` or :meth:`reopen`."""

    def __init__(
        self,
        root: Path,
        repo_id: str,
        features: dict[str, dict[str, Any]],
        build_meta: dict[str, Any],
        episodes: list[dict[str, Any]],
        checkpoint_every: int,
        dataset: LeRobotDataset | None,
        first_index: int = 0,
    ) -> None:
        self.root = root
        self.repo_id = repo_id
        self.features = features
        self.build_meta = build_meta
        self.episodes = episodes  # provenance rows of the episodes written so far
        self.checkpoint_every = checkpoint_every
        self._dataset = dataset
        self._uncommitted = 0
        # Plan index of the folder's first episode: 0, or the first index of a --shard build.
        self.first_index = first_index

    # ── opening ────────────────────────────────────────────────────────────────────────────────
    @classmethod
    def create(
        cls,
        root: Path,
        repo_id: str,
        features: dict[str, dict[str, Any]],
        build_meta: dict[str, Any],
        checkpoint_every: int,
        first_index: int = 0,
    ) -> DatasetStore:
        if root.exists() and any(root.iterdir()):
            raise BuildStateError(
                f"--root {root} already exists and is not empty: refusing to overwrite it. "
                "Pass --resume to continue an interrupted build there, or choose another --root."
            )
        if root.exists():
            root.rmdir()  # LeRobot's create() insists on making the folder itself
        dataset = cls._new_dataset(root, repo_id, features)
        store = cls(root, repo_id, features, build_meta, [], checkpoint_every, dataset, first_index)
        store._commit(dataset_finalized=False)
        return store

    @classmethod
    def reopen(
        cls,
        root: Path,
        repo_id: str,
        features: dict[str, dict[str, Any]],
        build_meta: dict[str, Any],
        checkpoint_every: int,
        first_index: int = 0,
    ) -> DatasetStore:
        """Roll ``root`` back to its last commit and get ready to append the next episode."""
        state = cls._read_state(root)
        if state is None:
            raise BuildStateError(f"--root {root}: no interrupted build to resume (no {STATE_DIR}/ state)")
        started = BuildConfig.comparable_recipe(state["recipe"])
        recipe = BuildConfig.comparable_recipe(build_meta["recipe"])
        if started != recipe:
            diff = sorted(k for k in set(started) | set(recipe) if started.get(k) != recipe.get(k))
            raise BuildStateError(
                f"--resume: the dataset in {root} was built with other settings ({', '.join(diff)}); "
                "resume with the original arguments or build into a new --root"
            )
        if state["repo_id"] != repo_id:
            # The repo id names the dataset, it is not in the episodes: the build continues and its
            # provenance records the new name.
            logger.warning("resuming %s (started as %r) as --repo-id %r", root, state["repo_id"], repo_id)
        code = {"versions": build_meta.get("versions"), "git": build_meta.get("git")}
        if state.get("code") not in (None, code):
            # Same recipe, other code: the episodes after the resume may differ from a rebuild's.
            logger.warning(
                "resuming %s with other code than it was started with: %s -> %s", root, state["code"], code
            )
        checkpoint = root / STATE_DIR / _CHECKPOINT
        cls._rollback(root, state, checkpoint)
        prune_journal(journal_dir(root), below=first_index + state["committed_episodes"], temporaries=True)
        episodes = read_jsonl(root / EPISODES_META)[: state["committed_episodes"]]
        if state["committed_episodes"] == 0:
            for sub in ("data", "meta", "images"):
                shutil.rmtree(root / sub, ignore_errors=True)
            keep = root / STATE_DIR
            tmp_state = root.parent / f".{root.name}.{os.getpid()}.state"
            shutil.move(str(keep), tmp_state)
            shutil.rmtree(root)
            dataset = cls._new_dataset(root, repo_id, features)
            shutil.move(str(tmp_state), root / STATE_DIR)
        else:
            dataset = None  # opened lazily with LeRobotDataset.resume
        logger.info("resuming %s after %d committed episodes", root, state["committed_episodes"])
        return cls(root, repo_id, features, build_meta, episodes, checkpoint_every, dataset, first_index)

    @staticmethod
    def _new_dataset(root: Path, repo_id: str, features: dict[str, dict[str, Any]]) -> LeRobotDataset:
        """An empty LeRobotDataset in ``root`` (which must not exist): no videos, our fps and robot type."""
        return LeRobotDataset.create(
            repo_id=repo_id,
            fps=FPS,
            features=features,
            root=root,
            robot_type=ROBOT_TYPE,
            use_videos=False,
            video_backend=VIDEO_BACKEND,
        )

    @staticmethod
    def _read_state(root: Path) -> dict[str, Any] | None:
        base = root / STATE_DIR
        # A crash between the two renames of _commit leaves the new checkpoint under "checkpoint.new".
        for name in (_CHECKPOINT, _CHECKPOINT + ".new"):
            path = base / name / _STATE
            if path.is_file():
                if name != _CHECKPOINT:
                    shutil.rmtree(base / _CHECKPOINT, ignore_errors=True)
                    os.replace(base / name, base / _CHECKPOINT)
                with open(base / _CHECKPOINT / _STATE) as fh:
                    data: dict[str, Any] = json.load(fh)
                return data
        return None

    @staticmethod
    def _rollback(root: Path, state: dict[str, Any], checkpoint: Path) -> None:
        committed: dict[str, int] = state["files"]
        for rel, size in _append_only_files(root).items():
            if rel not in committed:
                (root / rel).unlink()
            elif size != committed[rel]:
                raise BuildStateError(
                    f"{root / rel} changed after it was committed; the build state is damaged"
                )
        for name in committed:
            if not (root / name).is_file():
                raise BuildStateError(f"committed file {root / name} is missing; the build state is damaged")
        for mutable in _MUTABLE:
            saved = checkpoint / mutable.name
            if saved.is_file():
                (root / mutable).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(saved, root / mutable)
            elif (root / mutable).exists():
                (root / mutable).unlink()
        shutil.rmtree(root / "images", ignore_errors=True)
        for leftover in root.glob("tmp*"):  # LeRobot's temporary video folders
            if leftover.is_dir():
                shutil.rmtree(leftover, ignore_errors=True)

    @property
    def journal_dir(self) -> Path:
        return journal_dir(self.root)

    # ── writing ────────────────────────────────────────────────────────────────────────────────
    @property
    def n_episodes(self) -> int:
        return len(self.episodes)

    def _writer(self) -> LeRobotDataset:
        if self._dataset is None:
            self._dataset = LeRobotDataset.resume(self.repo_id, root=self.root, video_backend=VIDEO_BACKEND)
        return self._dataset

    def write(self, record: DatasetEpisode) -> None:
        """Append one finished episode (it must be the next one of the plan)."""
        expected = self.first_index + self.n_episodes
        if record.spec.index != expected:
            raise RuntimeError(f"episode {record.spec.index} written out of order (expected {expected})")
        with _sigint_deferred():
            dataset = self._writer()
            for t in range(record.length):
                dataset.add_frame(record.frame(t))
            fast_save_episode(dataset, record.stats)
            self.episodes.append(
                {
                    "episode_index": self.n_episodes,  # LeRobot's index; the plan index is "index"
                    "length": record.length,
                    **record.spec.to_dict(),
                    **record.provenance,
                }
            )
            self._uncommitted += 1
            if self._uncommitted >= self.checkpoint_every:
                self.commit()

    def commit(self) -> None:
        """Make every episode written so far durable."""
        with _sigint_deferred():
            if self._dataset is not None:
                self._dataset.finalize()
                self._dataset = None
            self._commit(dataset_finalized=True)

    def complete(self) -> None:
        """Commit, fix the normalisation statistics, write the card and drop the build state."""
        self.commit()
        fix_stats(self.root)
        meta = self._write_meta(complete=True)
        write_card(self.root, self.repo_id, meta)
        shutil.rmtree(self.root / STATE_DIR, ignore_errors=True)

    def _write_meta(self, complete: bool) -> dict[str, Any]:
        counts = Counter((row["expert"], row["map_spec"]) for row in self.episodes)
        meta = {
            **self.build_meta,
            "complete": complete,
            "episodes": self.n_episodes,
            "frames": int(sum(row["length"] for row in self.episodes)),
            "episodes_per_expert_and_map": [
                {"expert": e, "map": m, "episodes": n} for (e, m), n in sorted(counts.items())
            ],
            "totals": build_totals(self.episodes),
        }
        (self.root / BUILD_META).parent.mkdir(parents=True, exist_ok=True)
        write_jsonl_atomic(self.root / EPISODES_META, self.episodes)
        write_json_atomic(self.root / BUILD_META, meta)
        return meta

    def _commit(self, dataset_finalized: bool) -> None:
        self._write_meta(complete=False)
        base = self.root / STATE_DIR
        base.mkdir(exist_ok=True)
        new = base / (_CHECKPOINT + ".new")
        shutil.rmtree(new, ignore_errors=True)
        new.mkdir()
        for rel in _MUTABLE:
            if (self.root / rel).is_file():
                shutil.copy2(self.root / rel, new / rel.name)
        state = {
            "repo_id": self.repo_id,
            "recipe": self.build_meta["recipe"],
            "committed_episodes": self.n_episodes,
            "code": {"versions": self.build_meta.get("versions"), "git": self.build_meta.get("git")},
            "files": _append_only_files(self.root) if dataset_finalized else {},
        }
        for path in (*(self.root / d for d in _APPEND_ONLY), self.root / "meta"):
            if path.is_dir():
                _fsync_dir(path)
        write_json_atomic(new / _STATE, state)
        _fsync_dir(new)
        old = base / _CHECKPOINT
        if old.exists():
            shutil.rmtree(old)
        os.replace(new, old)
        _fsync_dir(base)
        self._uncommitted = 0
        prune_journal(self.journal_dir, below=self.first_index + self.n_episodes)

    def close_on_interrupt(self) -> None:
        """Ctrl-C: keep every episode whose ``save_episode`` returned."""
        if self._uncommitted:
            self.commit()
        elif self._dataset is not None:
            self._dataset.finalize()
            self._dataset = None
