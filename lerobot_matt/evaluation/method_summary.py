"""Per-method aggregation of the episode results into the reported tables."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from lerobot_matt.envs.world import metrics as M
from lerobot_matt.evaluation.episode_metrics import BEHAVIOUR_METRICS, EpisodeResult
from lerobot_matt.evaluation.stats import EpisodeStat, PooledInterval, episode_stat, pooled_interval

PAPER_METRICS: tuple[str, ...] = ("rmse", "nll", "entropy")


@dataclass(frozen=True)
class MethodSummary:
    """One row group of the report.

    Attributes:
        reference_table: the paper's Table aggregation (per-target time averages pooled over all targets
            of all episodes; mean ± population std; ``n`` = number of targets).
        reference_table_ci: the 95 % interval of each Table mean, episodes as the independent draws
            (``stats.pooled_interval``).
        paper: the paper's formulas, episode time averages; mean ± sample std over episodes, 95 % CI.
        reference_episode: the released eval scripts' per-episode average; same statistics.
        behaviour: ``BEHAVIOUR_METRICS`` over episodes; same statistics.
        targets_ever_detected: targets detected at least once, summed over episodes (of ``n_targets``).
    """

    method: str
    n_episodes: int
    n_targets: int
    seeds: tuple[int, ...]
    reference_table: dict[str, M.Summary]
    reference_table_ci: dict[str, PooledInterval]
    paper: dict[str, EpisodeStat]
    reference_episode: dict[str, EpisodeStat]
    behaviour: dict[str, EpisodeStat]
    targets_ever_detected: int
    wall_s: float


def summarize_method(method: str, results: Sequence[EpisodeResult]) -> MethodSummary:
    """Aggregate the episodes of one method (in any order)."""
    if not results:
        raise ValueError(f"summarize_method: no episodes for method {method!r}")
    wrong = sorted({r.method for r in results if r.method != method})
    if wrong:
        raise ValueError(f"summarize_method({method!r}) got episodes of {wrong}")
    ordered = sorted(results, key=lambda r: r.episode)
    return MethodSummary(
        method=method,
        n_episodes=len(ordered),
        n_targets=sum(r.n_targets for r in ordered),
        seeds=tuple(r.seed for r in ordered),
        reference_table=M.pool_targets([r.reference_targets for r in ordered]),
        reference_table_ci={
            k: pooled_interval([getattr(r.reference_targets, k) for r in ordered]) for k in PAPER_METRICS
        },
        paper={k: episode_stat([r.paper[k] for r in ordered]) for k in PAPER_METRICS},
        reference_episode={k: episode_stat([r.reference_episode[k] for r in ordered]) for k in PAPER_METRICS},
        behaviour={k: episode_stat([r.behaviour[k] for r in ordered]) for k in BEHAVIOUR_METRICS},
        targets_ever_detected=int(sum(r.behaviour["targets_ever_detected"] for r in ordered)),
        wall_s=float(sum(r.wall_s for r in ordered)),
    )
