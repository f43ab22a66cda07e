"""``build_dataset(config)``: expert rollouts in worker processes, written in order by one writer.

Workers (``multiprocessing``, fork on Linux) each build their own env and experts, generate whole
episodes and compute their LeRobot statistics; the parent writes them strictly in plan order through
``DatasetStore`` (LeRobot's ``add_frame`` -> ``save_episode`` -> ``finalize``), with at most two
episodes per worker in flight so memory stays bounded.
"""

from __future__ import annotations

import collections
import json
import multiprocessing as mp
import shutil
import signal
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from multiprocessing.pool import AsyncResult, Pool
from pathlib import Path
from typing import Any

from tqdm import tqdm

from lerobot_matt.dataset_builders.build_totals import build_totals, format_totals
from lerobot_matt.dataset_builders.config import BuildConfig
from lerobot_matt.dataset_builders.dataset_episode import DatasetEpisode, with_stats
from lerobot_matt.dataset_builders.experts.fallback_report import FallbackReport
from lerobot_matt.dataset_builders.features import dataset_features
from lerobot_matt.dataset_builders.journal import journal_path, journaled_indices, read_journal, write_journal
from lerobot_matt.dataset_builders.plan import EpisodeSpec, make_plan
from lerobot_matt.dataset_builders.provenance import build_metadata
from lerobot_matt.dataset_builders.shard import plan_indices
from lerobot_matt.dataset_builders.store import STATE_DIR, DatasetStore, journal_dir, read_build_meta

DEFAULT_SLOTS = 6


class BuildInterrupted(RuntimeError):
    """Ctrl-C: the episodes written so far are committed; ``--resume`` continues."""


@dataclass
class BuildSummary:
    root: Path
    repo_id: str
    episodes: int
    frames: int
    new_episodes: int
    new_frames: int
    seconds: float
    bytes_on_disk: int
    per_expert_and_map: dict[tuple[str, str], int] = field(default_factory=dict)
    replayed_episodes: int = 0  # finished before an interruption, written from the journal
    totals: dict[str, Any] = field(default_factory=dict)  # build_totals of every episode

    @property
    def frames_per_s(self) -> float:
        return self.new_frames / self.seconds if self.seconds > 0 else 0.0

    def format(self) -> str:
        lines = [
            f"dataset {self.repo_id} in {self.root}",
            f"  episodes {self.episodes} ({self.new_episodes} new), "
            f"frames {self.frames} ({self.new_frames} new)",
            f"  size on disk {self.bytes_on_disk / 1e6:.2f} MB "
            f"({self.bytes_on_disk / max(self.frames, 1) / 1e3:.2f} KB/frame)",
            f"  time {self.seconds:.1f} s ({self.frames_per_s:.0f} frames/s)"
            + (
                f", {self.replayed_episodes} episodes replayed from the journal"
                if self.replayed_episodes
                else ""
            ),
            "  episodes per expert and map:",
        ]
        lines += [f"    {e:<12} {m}: {n}" for (e, m), n in sorted(self.per_expert_and_map.items())]
        if self.totals:
            lines += [f"  {line}" for line in format_totals(self.totals)]
        return "\n".join(lines)


def n_slots(config: BuildConfig) -> int:
    value = config.env_kwargs.get("n_slots")
    return int(value) if value is not None else DEFAULT_SLOTS


# ── worker side ─────────────────────────────────────────────────────────────────────────────────
_WORKER: dict[str, Any] = {}


def _init_worker(config: BuildConfig) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is handled by the writer, which commits
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass
    _WORKER["config"] = config
    _WORKER["features"] = dataset_features(n_slots(config))
    if config.source == "env":
        from lerobot_matt.dataset_builders.episode_source import ExpertEpisodeSource

        _WORKER["source"] = ExpertEpisodeSource(config)


def _generate(spec: EpisodeSpec) -> DatasetEpisode:
    config: BuildConfig = _WORKER["config"]
    if config.source == "synthetic":
        from lerobot_matt.dataset_builders.synthetic import synthetic_episode

        record = synthetic_episode(spec, n_slots(config))
    else:
        record = _WORKER["source"].generate(spec)
    record = with_stats(record, _WORKER["features"])
    write_journal(journal_dir(config.root), record)
    return record


class _FromJournal:
    """A pending result that is already on disk (replayed after an interruption)."""

    def __init__(self, path: Path, features: dict[str, Any]) -> None:
        self._path = path
        self._features = features

    def get(self) -> DatasetEpisode:
        return with_stats(read_journal(self._path), self._features)


def _context() -> Any:
    # fork: workers start in milliseconds and inherit the imported modules; no OMPL object exists in
    # the parent. Elsewhere (macOS, Windows) spawn.
    return mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")


# ── writer side ─────────────────────────────────────────────────────────────────────────────────
def dir_size(root: Path) -> int:
    return sum(p.stat().st_size for p in root.rglob("*") if p.is_file())


def _dataset_env_params(config: BuildConfig) -> dict[str, Any] | None:
    if config.source != "env":
        return None
    from lerobot_matt.dataset_builders.episode_source import env_params

    return env_params(config)


def open_store(config: BuildConfig) -> DatasetStore:
    """Create the dataset folder, or roll an interrupted one back to its last commit (``resume``)."""
    features = dataset_features(n_slots(config))
    meta = build_metadata(config, _dataset_env_params(config))
    first = plan_indices(config.episodes, config.shard).start
    if config.resume and config.root.exists():
        if not (config.root / STATE_DIR).exists() and _is_empty_lerobot_folder(config.root):
            # Killed between LeRobot's create() and our first commit: nothing was written yet.
            shutil.rmtree(config.root)
        else:
            return DatasetStore.reopen(
                config.root, config.repo_id, features, meta, config.checkpoint_every, first_index=first
            )
    return DatasetStore.create(
        config.root, config.repo_id, features, meta, config.checkpoint_every, first_index=first
    )


def _is_empty_lerobot_folder(root: Path) -> bool:
    info = root / "meta" / "info.json"
    if any(root.glob("data/**/*.parquet")):
        return False
    if not info.is_file():
        return not any(p for p in root.rglob("*") if p.is_file())
    try:
        return int(json.loads(info.read_text()).get("total_episodes", 1)) == 0
    except (ValueError, OSError):
        return False


def _completed_summary(config: BuildConfig, meta: dict[str, Any], t0: float) -> BuildSummary:
    if BuildConfig.comparable_recipe(meta["recipe"]) != config.recipe():
        from lerobot_matt.dataset_builders.store import BuildStateError

        raise BuildStateError(f"--resume: {config.root} is a complete dataset built with other settings")
    return BuildSummary(
        root=config.root,
        repo_id=config.repo_id,
        episodes=meta["episodes"],
        frames=meta["frames"],
        new_episodes=0,
        new_frames=0,
        seconds=time.perf_counter() - t0,
        bytes_on_disk=dir_size(config.root),
        per_expert_and_map={
            (r["expert"], r["map"]): r["episodes"] for r in meta["episodes_per_expert_and_map"]
        },
        totals=meta.get("totals", {}),
    )


def build_dataset(config: BuildConfig, progress: bool = True) -> BuildSummary:
    """Build (or, with ``config.resume``, finish) the dataset described by ``config``."""
    t0 = time.perf_counter()
    if config.resume:
        meta = read_build_meta(config.root)
        if meta is not None and meta.get("complete"):
            return _completed_summary(config, meta, t0)
    plan = make_plan(config)
    store = open_store(config)
    start = store.n_episodes
    todo = plan[start:]
    new_frames = 0
    # Plan indices, not positions: a shard's episodes start at its first plan index.
    journaled = {spec.index for spec in todo} & journaled_indices(store.journal_dir)
    # Fork the workers before tqdm starts its monitor thread: fewer threads in the parent at fork time.
    pool: Pool | None = _context().Pool(config.workers, _init_worker, (config,)) if todo else None
    bar = tqdm(total=len(plan), initial=start, unit="ep", desc="build-dataset", disable=not progress)
    try:
        if pool is not None:
            features = dataset_features(n_slots(config))
            active: Pool = pool

            def submit(spec: EpisodeSpec) -> AsyncResult | _FromJournal:
                if spec.index in journaled:
                    return _FromJournal(journal_path(store.journal_dir, spec.index), features)
                return active.apply_async(_generate, (spec,))

            pending: collections.deque[AsyncResult | _FromJournal] = collections.deque()
            queue = iter(todo)
            fallbacks = FallbackReport()  # one warning per build when the rate is abnormal
            window = 2 * config.workers
            for spec in queue:
                pending.append(submit(spec))
                if len(pending) >= window:
                    break
            while pending:
                record: DatasetEpisode = pending.popleft().get()
                next_spec = next(queue, None)
                if next_spec is not None:
                    pending.append(submit(next_spec))
                store.write(record)
                fallbacks.add(
                    f"{record.spec.index} ({record.spec.expert} on {record.spec.map_spec})",
                    record.provenance.get("expert_fallbacks", {}),
                    int(record.provenance.get("expert_decisions", 0)),
                )
                new_frames += record.length
                bar.update(1)
                bar.set_postfix(
                    frames=store_frames(store), fps=f"{new_frames / (time.perf_counter() - t0):.0f}"
                )
            pool.close()
            pool.join()
            pool = None
        store.complete()
    except KeyboardInterrupt as exc:
        if pool is not None:
            pool.terminate()
            pool = None
        store.close_on_interrupt()
        raise BuildInterrupted(
            f"interrupted: {store.n_episodes} of {len(plan)} episodes are saved in {config.root}; "
            "run the same command with --resume to continue"
        ) from exc
    except BaseException:
        # A failing worker or writer: keep what was written, so --resume can continue after the fix.
        if pool is not None:
            pool.terminate()
            pool = None
        store.close_on_interrupt()
        raise
    finally:
        if pool is not None:
            pool.terminate()
        bar.close()
    counts = Counter((row["expert"], row["map_spec"]) for row in store.episodes)
    return BuildSummary(
        root=config.root,
        repo_id=config.repo_id,
        episodes=store.n_episodes,
        frames=store_frames(store),
        new_episodes=len(todo),
        new_frames=new_frames,
        seconds=time.perf_counter() - t0,
        bytes_on_disk=dir_size(config.root),
        per_expert_and_map=dict(counts),
        replayed_episodes=len(journaled),
        totals=build_totals(store.episodes),
    )


def store_frames(store: DatasetStore) -> int:
    return int(sum(row["length"] for row in store.episodes))
