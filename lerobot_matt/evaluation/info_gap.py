"""What the policy cannot see: how often an expert's goal lies outside the egocentric map, how far away.

The learned policy sees the floor plan only through the ego map (``envs.world.ego_map``: ``size`` x
``size`` cells of ``px_per_cell`` px centred on the agent, its heading along +column). ``record_goals``
runs one expert for one episode in the evaluation env (the protocol's preset, as ``lerobot-matt
evaluate`` runs it, same seeding, so the trajectories are evaluate's) and records, at every decision,
the goal the expert heads for (``Expert.goal_xy`` / ``goal_kind``) and where it lies in the ego frame of
the pose the decision was taken from (``ego_map.world_to_ego`` / ``in_ego_crop``, the inverse of the
transform the env samples the ego map with). ``run_info_gap`` does that for every (expert, map, seed).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import re
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from lerobot_matt._registration import GYM_ID, register_gym
from lerobot_matt.envs.presets import REFERENCE_EPISODE_STEPS
from lerobot_matt.envs.world import validation as check
from lerobot_matt.envs.world.ego_map import in_ego_crop, world_to_ego
from lerobot_matt.envs.world.map_spec import parse_map_spec
from lerobot_matt.evaluation.config import PROTOCOLS, EvaluationInputError, Protocol

EXPERT_NAMES = ("frontier", "uncertainty", "time")
# Every Expert.goal_kind; a decision's kind is stored as its index.
GOAL_KINDS = ("frontier", "revisit", "none", "look", "viewpoint", "mean", "hold")


@dataclass(frozen=True)
class InfoGapConfig:
    """Everything ``lerobot-matt info-gap`` needs.

    Attributes:
        maps: map specs (``map_spec`` grammar); a bare family (``procedural``) draws one plan per seed,
            as the env does. Every map runs every seed.
        seeds: episode seeds (the env's spawns and targets; the expert's RNG is seeded with them too).
        experts: expert names (``dataset_builders.experts.EXPERTS``).
        protocol: the env preset (``reference`` or ``paper``), as ``lerobot-matt evaluate --protocol``.
        max_steps: env steps per episode.
        workers: parallel worker processes (1 = run in this process).
        out_dir: where ``info_gap.json`` / ``info_gap.md`` go.
        progress: show a progress bar.
    """

    maps: tuple[str, ...]
    seeds: tuple[int, ...]
    experts: tuple[str, ...] = EXPERT_NAMES
    protocol: Protocol = "reference"
    max_steps: int = REFERENCE_EPISODE_STEPS
    workers: int = 1
    out_dir: Path = field(default_factory=lambda: Path("outputs/info_gap"))
    progress: bool = True

    def __post_init__(self) -> None:
        if not self.maps:
            raise EvaluationInputError("InfoGapConfig.maps must hold at least one map spec")
        for spec in self.maps:
            try:
                parse_map_spec(spec)
            except ValueError as exc:
                raise EvaluationInputError(f"InfoGapConfig.maps: {exc}") from None
        if len(set(self.maps)) != len(self.maps):
            raise EvaluationInputError(f"InfoGapConfig.maps has duplicates: {self.maps}")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds) or any(s < 0 for s in self.seeds):
            raise EvaluationInputError(
                f"InfoGapConfig.seeds must be distinct ints >= 0, at least one; got {self.seeds}"
            )
        unknown = sorted(set(self.experts) - set(EXPERT_NAMES))
        if not self.experts or unknown or len(set(self.experts)) != len(self.experts):
            raise EvaluationInputError(
                f"InfoGapConfig.experts must be distinct names of {EXPERT_NAMES}, got {self.experts}"
            )
        try:
            check.one_of("InfoGapConfig", "protocol", self.protocol, PROTOCOLS)
            check.each_field(self, check.positive_int, "max_steps", "workers")
        except ValueError as exc:
            raise EvaluationInputError(str(exc)) from None


def map_family(spec: str) -> str:
    """The group a map's numbers are pooled in: a procedural spec's family (``procedural-tight:7`` ->
    ``procedural-tight``), a file's name without its suffix and a trailing ``_<number>``
    (``train_map_2.png`` -> ``train_map``, ``evaluation_map.png`` -> ``evaluation_map``)."""
    ms = parse_map_spec(spec, check_file=False)
    if ms.family is not None:
        return ms.family
    assert ms.path is not None
    return re.sub(r"_\d+$", "", ms.path.stem)


@dataclass(frozen=True)
class EpisodeGoals:
    """One expert episode, one entry per decision (the steps the expert was asked for an action).

    Attributes:
        expert / map_spec / family / seed: which episode (``family`` = ``map_family(map_spec)``).
        plan: the map the episode ran on (the drawn plan ``FAMILY:SEED`` for a bare family).
        step: (D,) the env step of each decision (0 = the spawn state).
        track: (D,) bool, the expert was in track mode (else explore).
        kind: (D,) int8 index into ``GOAL_KINDS``.
        inside: (D,) bool, the goal lies in the ego map's crop of that decision's pose.
        distance_px: (D,) Euclidean distance agent -> goal.
        extent_px: (D,) max(|along|, |across|) of the goal in the ego frame: the half side of the
            smallest agent-centred, heading-aligned square that holds it.
        explored: explored free fraction at the end of the episode.
    """

    expert: str
    map_spec: str
    family: str
    seed: int
    plan: str
    step: np.ndarray
    track: np.ndarray
    kind: np.ndarray
    inside: np.ndarray
    distance_px: np.ndarray
    extent_px: np.ndarray
    explored: float

    @property
    def n_decisions(self) -> int:
        return int(self.track.shape[0])


def make_info_gap_env(map_spec: str, protocol: str, max_steps: int) -> gym.Env:
    """``lerobot_matt/Tracking-v0`` with the protocol's preset; unlike the evaluator's env a bare
    family is allowed (a new plan per episode, drawn from the episode seed)."""
    register_gym()
    try:
        env = gym.make(GYM_ID, map=map_spec, preset=protocol, max_episode_steps=max_steps)
    except (ValueError, OSError) as exc:
        raise EvaluationInputError(f"map {map_spec!r} does not load: {exc}") from exc
    env.unwrapped.max_episode_steps = max_steps  # type: ignore[attr-defined]
    return env


def record_goals(expert: Any, env: gym.Env, map_spec: str, seed: int, max_steps: int) -> EpisodeGoals:
    """One episode of ``expert`` (a ``dataset_builders.experts.Expert``) as ``lerobot-matt evaluate``
    runs it: ``env.reset(seed)``, the expert's RNG seeded with ``seed``, no query once the agent is
    frozen, until the env ends the episode or ``max_steps``."""
    from lerobot_matt.dataset_builders.experts import TRACK, ExpertView

    env.reset(seed=seed)
    base: Any = env.unwrapped
    expert.reset(base.occupancy, base.params, np.random.default_rng(seed))
    ego = base.params.ego
    poses, goals, steps, track, kinds = [], [], [], [], []
    for _ in range(max_steps):
        ws = base.world_state
        if ws.frozen:
            break  # the evaluator stops querying a frozen agent: no decisions any more
        view = ExpertView.from_world_state(ws)
        action = expert.act(view)
        goal = expert.goal_xy
        assert goal is not None, "Expert.act sets the goal"
        poses.append(np.array(view.pose, dtype=np.float64))
        goals.append(goal)
        steps.append(view.step)
        track.append(expert.mode == TRACK)
        kinds.append(GOAL_KINDS.index(expert.goal_kind))
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    pose = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    goal_xy = np.asarray(goals, dtype=np.float64).reshape(-1, 2)
    ego_xy = world_to_ego(pose, goal_xy)
    return EpisodeGoals(
        expert=str(expert.name),
        map_spec=map_spec,
        family=map_family(map_spec),
        seed=seed,
        plan=str(base.occupancy.name),
        step=np.asarray(steps, dtype=np.int64),
        track=np.asarray(track, dtype=bool),
        kind=np.asarray(kinds, dtype=np.int8),
        inside=in_ego_crop(pose, goal_xy, ego),
        distance_px=np.hypot(*(goal_xy - pose[:, :2]).T),
        extent_px=np.abs(ego_xy).max(axis=-1, initial=0.0),
        explored=float(base.world_state.known_count / base.occupancy.n_free),
    )


@dataclass(frozen=True)
class GoalTask:
    """One (expert, map, seed) episode."""

    expert: str
    map_spec: str
    seed: int


def plan_goal_tasks(cfg: InfoGapConfig) -> list[GoalTask]:
    """Map-major, then seed, then expert: the experts of one episode run back to back."""
    return [GoalTask(e, m, s) for m in cfg.maps for s in cfg.seeds for e in cfg.experts]


class _Worker:
    """Per-process cache: one env per map spec, one expert per name (its planning grid is reused)."""

    def __init__(self, protocol: str, max_steps: int) -> None:
        self.protocol = protocol
        self.max_steps = max_steps
        self.envs: dict[str, gym.Env] = {}
        self.experts: dict[str, Any] = {}

    def run(self, task: GoalTask) -> EpisodeGoals:
        from lerobot_matt.dataset_builders.experts import make_expert

        if task.map_spec not in self.envs:
            self.envs[task.map_spec] = make_info_gap_env(task.map_spec, self.protocol, self.max_steps)
        if task.expert not in self.experts:
            self.experts[task.expert] = make_expert(task.expert)
        env, expert = self.envs[task.map_spec], self.experts[task.expert]
        return record_goals(expert, env, task.map_spec, task.seed, self.max_steps)


_WORKER: _Worker | None = None


def _init_worker(protocol: str, max_steps: int) -> None:
    global _WORKER
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _WORKER = _Worker(protocol, max_steps)


def _run_task(task: GoalTask) -> EpisodeGoals:
    assert _WORKER is not None, "worker not initialised"
    try:
        return _WORKER.run(task)
    except EvaluationInputError:
        raise
    except Exception as exc:
        raise RuntimeError(
            f"expert {task.expert!r}, map {task.map_spec!r}, seed {task.seed} failed: {exc!r}"
        ) from exc


def _serial(cfg: InfoGapConfig, tasks: list[GoalTask]) -> Iterator[EpisodeGoals]:
    _init_worker(cfg.protocol, cfg.max_steps)
    for task in tasks:
        yield _run_task(task)


def _parallel(cfg: InfoGapConfig, tasks: list[GoalTask], workers: int) -> Iterator[EpisodeGoals]:
    # forkserver: a clean interpreter per worker, as the evaluator's workers.
    ctx = mp.get_context("forkserver")
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_init_worker, initargs=(cfg.protocol, cfg.max_steps)
    ) as pool:
        pending: set[Future[EpisodeGoals]] = {pool.submit(_run_task, t) for t in tasks}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                exc = fut.exception()
                if exc is not None:
                    pool.shutdown(wait=False, cancel_futures=True)
                    raise exc
                yield fut.result()


def run_info_gap(cfg: InfoGapConfig) -> list[EpisodeGoals]:
    """Every (expert, map, seed) episode, in ``plan_goal_tasks`` order whatever the workers did.

    Every map is loaded first, so a bad one fails before any episode runs."""
    for spec in cfg.maps:
        make_info_gap_env(spec, cfg.protocol, cfg.max_steps).close()
    tasks = plan_goal_tasks(cfg)
    workers = min(cfg.workers, len(tasks))
    done: dict[GoalTask, EpisodeGoals] = {}
    with tqdm(total=len(tasks), desc="info-gap", unit="episode", disable=not cfg.progress) as bar:
        stream = _serial(cfg, tasks) if workers <= 1 else _parallel(cfg, tasks, workers)
        for result in stream:
            done[GoalTask(result.expert, result.map_spec, result.seed)] = result
            bar.set_postfix_str(f"{result.expert} {result.map_spec} seed {result.seed}")
            bar.update(1)
    return [done[t] for t in tasks]
