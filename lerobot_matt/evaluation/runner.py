"""Orchestration of ``lerobot-matt evaluate``: validate everything, run the episodes in parallel
processes (same seeds -> same spawns and target trajectories for every method), then aggregate, write
the tables and draw the figures."""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import platform
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from lerobot_matt.evaluation.config import EvaluateConfig, EvaluationInputError, MethodSpec
from lerobot_matt.evaluation.env_factory import make_eval_env
from lerobot_matt.evaluation.episode_metrics import EpisodeResult, evaluate_record
from lerobot_matt.evaluation.evaluation_episode import run_evaluation_episode
from lerobot_matt.evaluation.learned import is_policy_checkpoint, policy_fingerprint
from lerobot_matt.evaluation.method_summary import MethodSummary
from lerobot_matt.evaluation.methods import (
    BUILTIN_KINDS,
    Method,
    MethodKind,
    get_method_kind,
    register_method_kind,
    validate_spec,
)
from lerobot_matt.evaluation.report import write_report

logger = logging.getLogger(__name__)

REFERENCE_COV_CAP_PX = 250.0  # eval_core.clip_cov2d of the released code


@dataclass(frozen=True)
class EpisodeTask:
    """One (method, seed) episode; ``snapshot_steps`` is non-empty only for the plotted episode."""

    spec: MethodSpec
    seed: int
    episode: int
    snapshot_steps: tuple[int, ...] = ()


@dataclass
class EvaluationOutput:
    """What ``evaluate`` returns: the per-method summaries, the episodes and the written files."""

    summaries: list[MethodSummary]
    episodes: list[EpisodeResult]
    files: dict[str, Path] = field(default_factory=dict)
    wall_s: float = 0.0


def validate_inputs(cfg: EvaluateConfig) -> None:
    """Fail before any episode runs, naming the culprit: unknown methods, checkpoints, the map, the env."""
    for spec in cfg.methods:
        validate_spec(spec)
    env = make_eval_env(cfg.map_spec, cfg.protocol, cfg.max_steps)
    env.close()


def snapshot_steps(max_steps: int, n: int) -> tuple[int, ...]:
    """``n`` evenly spaced timesteps ending at ``max_steps`` (e.g. 250, 500, 750, 1000)."""
    return tuple(sorted({round(max_steps * (i + 1) / n) for i in range(n)}))


def plan_tasks(cfg: EvaluateConfig) -> list[EpisodeTask]:
    """Episode-major order, so the progress bar advances through all methods together."""
    shots = snapshot_steps(cfg.max_steps, cfg.n_snapshots)
    return [
        EpisodeTask(spec, seed, i, shots if i == cfg.plot_episode else ())
        for i, seed in enumerate(cfg.seeds)
        for spec in cfg.methods
    ]


class _Worker:
    """Per-process cache of the env and the built methods (checkpoints load once per process)."""

    def __init__(self, cfg: EvaluateConfig) -> None:
        self.cfg = cfg
        self.env: gym.Env | None = None
        self.methods: dict[MethodSpec, Method] = {}

    def run(self, task: EpisodeTask) -> EpisodeResult:
        if self.env is None:
            self.env = make_eval_env(self.cfg.map_spec, self.cfg.protocol, self.cfg.max_steps)
        kind = get_method_kind(task.spec.kind)
        if task.spec not in self.methods:
            self.methods[task.spec] = kind.build(task.spec, self.cfg.device)
        record = run_evaluation_episode(
            self.env,
            self.methods[task.spec],
            method_name=task.spec.label,
            seed=task.seed,
            episode=task.episode,
            max_steps=self.cfg.max_steps,
            snapshot_steps=task.snapshot_steps,
            prior_only=kind.prior_only,
            sampling_seed=self.cfg.sampling_seed,
        )
        base: Any = self.env.unwrapped
        sigma_bar = float(base.params.kalman.sigma_bar_px)
        result = evaluate_record(record, sigma_bar_px=sigma_bar, cov_cap_px=REFERENCE_COV_CAP_PX)
        interventions = getattr(self.methods[task.spec], "interventions", None)
        if interventions is not None:
            result.behaviour["interventions"] = float(interventions)
        return result


_WORKER: _Worker | None = None


def _init_worker(cfg: EvaluateConfig, extra_kinds: tuple[MethodKind, ...] = ()) -> None:
    global _WORKER
    for kind in extra_kinds:
        register_method_kind(kind, replace=True)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # only the learned methods need torch
        pass
    _WORKER = _Worker(cfg)


def _run_task(task: EpisodeTask) -> EpisodeResult:
    assert _WORKER is not None, "worker not initialised"
    try:
        return _WORKER.run(task)
    except Exception as exc:
        raise RuntimeError(f"method {task.spec.label!r}, seed {task.seed} failed: {exc!r}") from exc


def _run_serial(cfg: EvaluateConfig, tasks: list[EpisodeTask], bar: tqdm) -> list[EpisodeResult]:
    _init_worker(cfg)
    results = []
    for task in tasks:
        bar.set_postfix_str(f"{task.spec.label} seed {task.seed}")
        results.append(_run_task(task))
        bar.update(1)
    return results


def _runtime_kinds(cfg: EvaluateConfig) -> tuple[MethodKind, ...]:
    """Kinds registered at run time (not built in): a fresh worker interpreter would not know them."""
    return tuple(get_method_kind(s.kind) for s in cfg.methods if s.kind not in BUILTIN_KINDS)


def _run_parallel(cfg: EvaluateConfig, tasks: list[EpisodeTask], bar: tqdm) -> list[EpisodeResult]:
    # forkserver: a clean interpreter per worker (no inherited torch threads or open files).
    ctx = mp.get_context("forkserver")
    results: list[EpisodeResult] = []
    with ProcessPoolExecutor(
        max_workers=cfg.workers, mp_context=ctx, initializer=_init_worker, initargs=(cfg, _runtime_kinds(cfg))
    ) as pool:
        pending: set[Future[EpisodeResult]] = {pool.submit(_run_task, t) for t in tasks}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                exc = fut.exception()
                if exc is not None:
                    pool.shutdown(wait=False, cancel_futures=True)
                    raise exc
                result = fut.result()
                results.append(result)
                bar.set_postfix_str(f"{result.method} seed {result.seed}")
                bar.update(1)
    return results


def evaluate(cfg: EvaluateConfig) -> EvaluationOutput:
    """Validate, run every (method, seed) episode, aggregate, write results and figures to ``out_dir``."""
    start = time.perf_counter()
    validate_inputs(cfg)
    tasks = plan_tasks(cfg)
    workers = min(cfg.workers, len(tasks))
    with tqdm(total=len(tasks), desc="evaluate", unit="episode", disable=not cfg.progress) as bar:
        if workers <= 1:
            results = _run_serial(cfg, tasks, bar)
        else:
            results = _run_parallel(cfg, tasks, bar)
    meta: dict[str, Any] = {
        "map": cfg.map_spec,
        "protocol": cfg.protocol,
        "seeds": list(cfg.seeds),
        "seeds_text": seeds_text(cfg.seeds),
        "n_episodes": len(cfg.seeds),
        "max_steps": cfg.max_steps,
        "sampling_seed": cfg.sampling_seed,
        "methods": [_method_meta(s) for s in cfg.methods],
        "plot_episode": cfg.plot_episode,
        "workers": workers,
        "wall_s": time.perf_counter() - start,
        "compute": compute_meta(),
    }
    summaries, files = write_report(cfg.out_dir, [s.label for s in cfg.methods], results, meta)
    return EvaluationOutput(
        summaries=summaries, episodes=results, files=files, wall_s=time.perf_counter() - start
    )


def compute_meta() -> dict[str, str]:
    """What ran the policies: a closed loop amplifies float rounding, so the same command gives other
    figures under another ATen kernel set (``ATEN_CPU_CAPABILITY``) or torch (docs/evaluation.md)."""
    import torch

    return {
        "aten_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "torch": torch.__version__,
        "machine": platform.machine(),
    }


def _method_meta(spec: MethodSpec) -> dict[str, Any]:
    """A method's entry of the meta: its kind and checkpoint, and for a LeRobot policy checkpoint the
    sha256 of its weights and its config (``learned.policy_fingerprint``), which tie the results to them."""
    entry: dict[str, Any] = {
        "kind": spec.kind,
        "checkpoint": str(spec.checkpoint) if spec.checkpoint else None,
    }
    if spec.checkpoint is not None and is_policy_checkpoint(spec.checkpoint):
        entry |= policy_fingerprint(spec.checkpoint)
    return entry


def seeds_text(seeds: tuple[int, ...]) -> str:
    arr = np.asarray(seeds)
    if arr.size > 1 and np.all(np.diff(arr) == 1):
        return f"{arr[0]}..{arr[-1]}"
    return ", ".join(str(s) for s in seeds)


__all__ = [
    "EpisodeTask",
    "EvaluationInputError",
    "EvaluationOutput",
    "evaluate",
    "plan_tasks",
    "validate_inputs",
]
