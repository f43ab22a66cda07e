"""``build_dataset(config)``: expert rollouts in worker processes, written in order by one writer.

Workers (``multiprocessing``) each build their own env and experts, generate whole episodes and compute
their LeRobot statistics; the parent writes them strictly in plan order through ``DatasetStore``
(LeRobot's ``add_frame`` -> ``save_episode`` -> ``finalize``), with at most two episodes per worker in
flight so memory stays bounded.

Start method: ``forkserver`` on Linux, ``spawn`` elsewhere; never a fork of the writer. The writer is
multi-threaded by the time it starts workers (pyarrow's jemalloc thread from the first import, plus
whatever threads the caller runs: a test runner's, torch's, a progress bar's), and a child forked while
another thread holds a lock (the import lock, a logging handler's, an allocator's) can wait on it
forever. The fork server is a fresh interpreter (started by fork + exec, once per writer process) that
imports the worker modules once (:data:`WORKER_MODULES`) and then forks each worker, so workers still
start in milliseconds with the builder, the env and the experts imported. It runs no Python thread
besides its main one; its one other thread is jemalloc's idle background thread (started by the pyarrow
import), which jemalloc's own fork handlers make safe (they take its locks before the fork and reset the
thread state in the child). What a worker gets is pickled: the ``BuildConfig`` (initialiser argument)
and one ``EpisodeSpec`` per task, both plain data; each worker builds its own OMPL planners, and no
OMPL object exists in the writer. As with any spawn-like start method, a script that calls
``build_dataset`` must do so under ``if __name__ == "__main__":`` (the workers import the main
module); a worker that dies, for that or any other reason, fails the build with ``BrokenProcessPool``.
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
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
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
    # CPU time the workers spent on the new episodes (generation, statistics, journal), measured in the
    # workers themselves: forkserver workers are the server's children, so the writer's RUSAGE_CHILDREN
    # never sees them. Excludes the workers' start-up.
    worker_cpu_seconds: float = 0.0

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


def _generate(spec: EpisodeSpec) -> tuple[DatasetEpisode, float]:
    """The episode of ``spec``, journaled, and the worker CPU seconds it took."""
    cpu0 = time.process_time()
    config: BuildConfig = _WORKER["config"]
    if config.source == "synthetic":
        from lerobot_matt.dataset_builders.synthetic import synthetic_episode

        record = synthetic_episode(spec, n_slots(config))
    else:
        record = _WORKER["source"].generate(spec)
    record = with_stats(record, _WORKER["features"])
    write_journal(journal_dir(config.root), record)
    return record, time.process_time() - cpu0


class _FromJournal:
    """A pending result that is already on disk (replayed after an interruption)."""

    def __init__(self, path: Path, features: dict[str, Any]) -> None:
        self._path = path
        self._features = features

    def result(self) -> tuple[DatasetEpisode, float]:
        return with_stats(read_journal(self._path), self._features), 0.0  # generated by an earlier build


# What the fork server imports before it forks any worker: everything ``_init_worker`` and ``_generate``
# use (torch and LeRobot through the package, the env and the experts), so no worker imports them again.
WORKER_MODULES = ("lerobot_matt.dataset_builders.builder", "lerobot_matt.dataset_builders.episode_source")


def _context() -> Any:
    """``forkserver`` on Linux, ``spawn`` elsewhere (see the module docstring for why not fork)."""
    if not sys.platform.startswith("linux"):
        return mp.get_context("spawn")
    ctx = mp.get_context("forkserver")
    # Process-wide and read only when the server starts (the first forkserver process of this
    # interpreter); "__main__" is Python's own default entry, kept for other forkserver users.
    ctx.set_forkserver_preload(["__main__", *WORKER_MODULES])
    return ctx


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Stop the workers now, as ``Pool.terminate`` did: queued episodes are dropped and running ones
    killed (what they journaled stays for ``--resume``), instead of waiting for them to finish."""
    # The executor has no public way to kill its workers before Python 3.14 (terminate_workers).
    workers = list((pool._processes or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for worker in workers:
        worker.terminate()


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
    worker_cpu = 0.0
    # ProcessPoolExecutor, not multiprocessing.Pool: a worker that dies (killed, out of memory, or a main
    # module that is not import-safe) fails the build with BrokenProcessPool; Pool would replace the
    # worker and wait forever for the episode it was generating.
    pool: ProcessPoolExecutor | None = (
        ProcessPoolExecutor(config.workers, _context(), _init_worker, (config,)) if todo else None
    )
    bar = tqdm(total=len(plan), initial=start, unit="ep", desc="build-dataset", disable=not progress)
    try:
        if pool is not None:
            features = dataset_features(n_slots(config))
            active: ProcessPoolExecutor = pool

            def submit(spec: EpisodeSpec) -> Future[tuple[DatasetEpisode, float]] | _FromJournal:
                if spec.index in journaled:
                    return _FromJournal(journal_path(store.journal_dir, spec.index), features)
                return active.submit(_generate, spec)

            pending: collections.deque[Future[tuple[DatasetEpisode, float]] | _FromJournal]
            pending = collections.deque()
            queue = iter(todo)
            fallbacks = FallbackReport()  # one warning per build when the rate is abnormal
            window = 2 * config.workers
            for spec in queue:
                pending.append(submit(spec))
                if len(pending) >= window:
                    break
            while pending:
                record, cpu = pending.popleft().result()
                worker_cpu += cpu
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
            pool.shutdown()
            pool = None
        store.complete()
    except KeyboardInterrupt as exc:
        if pool is not None:
            _terminate(pool)
            pool = None
        store.close_on_interrupt()
        raise BuildInterrupted(
            f"interrupted: {store.n_episodes} of {len(plan)} episodes are saved in {config.root}; "
            "run the same command with --resume to continue"
        ) from exc
    except BrokenProcessPool as exc:
        if pool is not None:
            _terminate(pool)
            pool = None
        store.close_on_interrupt()
        raise BrokenProcessPool(
            f"a build worker process died ({exc}); {store.n_episodes} of {len(plan)} episodes are saved "
            f"in {config.root}. Killed or out of memory? Run the same command with --resume. Called from "
            "a script? The workers import the main module: call build_dataset under "
            'if __name__ == "__main__":'
        ) from exc
    except BaseException:
        # A failing worker or writer: keep what was written, so --resume can continue after the fix.
        if pool is not None:
            _terminate(pool)
            pool = None
        store.close_on_interrupt()
        raise
    finally:
        if pool is not None:
            _terminate(pool)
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
        worker_cpu_seconds=worker_cpu,
    )


def store_frames(store: DatasetStore) -> int:
    return int(sum(row["length"] for row in store.episodes))
