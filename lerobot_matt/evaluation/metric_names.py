"""The name of every tracking metric in ``lerobot-matt evaluate``'s files: each says which formula it is.

"RMSE / NLL / entropy" stands for two different computations (docs/evaluation.md, "What is reported"),
whose values differ by orders of magnitude on the same episodes (a per-step RMSE of a few px where
the Table's is hundreds):

* **The per-target terms of the authors' evaluation** (``envs.world.metrics.reference_step_terms``): per
  target and step, the squared error, NLL and differential entropy of the raw Kalman belief (the
  map-centre prior while undetected), covariance eigenvalues clipped to [1e-3², 250²].

  - ``table_*``: aggregated as the authors computed the paper's Table: per target, time average over
    every step, detected or not (RMSE = sqrt of the mean); pooled over all targets of all episodes.
  - ``released_*``: aggregated as the authors' released eval scripts print them per episode: mean over
    the episode's existing (step, target) pairs.

* **The paper's per-step formulas** (its RMSE / NLL / entropy equations, section "Episode-Averaged
  Results"; ``envs.world.metrics.step_metrics``): per step over the detected set I^(D), undetected
  targets as N(0, Sigma_bar); RMSE = mean ||y - mu|| over I^(D), entropy = sum of log det.
  ``*_per_step``: their time average per episode, the names the env uses in ``info["episode_metrics"]``
  and the ``lerobot-eval`` JSONL (``envs.episode_summary.PER_STEP_NAMES``).

The code keys the three metrics of each aggregation by ``rmse`` / ``nll`` / ``entropy``
(``method_summary.PAPER_METRICS``, ``EpisodeResult.paper``); these names are what files and pages show.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from lerobot_matt.envs.episode_summary import PER_STEP_NAMES


@dataclass(frozen=True)
class MetricName:
    """How one metric is written.

    Attributes:
        key: the JSON key, CSV column and ``results.csv`` metric name.
        label: the column header of ``results.md`` and of the demo page.
        formula: what it computes (``results.json`` carries it next to the numbers).
    """

    key: str
    label: str
    formula: str


_TABLE_TERMS = (
    "the per-target terms of the authors' evaluation (raw Kalman belief, covariance clipped to 250²), "
    "time-averaged per target over every step, detected or not, and pooled over all targets of all "
    "episodes, as the authors computed the paper's Table"
)
_RELEASED_TERMS = (
    "the per-target terms of the authors' evaluation (raw Kalman belief, covariance clipped to 250²), "
    "averaged per episode over its existing (step, target) pairs, as the authors' released eval "
    "scripts print them"
)
_PER_STEP = (
    "the paper's per-step formula over the detected set I^(D) (undetected targets as N(0, Sigma_bar)), "
    "time-averaged per episode"
)

TABLE: Final[dict[str, MetricName]] = {
    "rmse": MetricName("table_rmse_px", "Table RMSE [px]", f"sqrt of the mean squared error; {_TABLE_TERMS}"),
    "nll": MetricName("table_nll", "Table NLL", f"negative log-likelihood; {_TABLE_TERMS}"),
    "entropy": MetricName("table_entropy", "Table entropy", f"differential entropy; {_TABLE_TERMS}"),
}
RELEASED: Final[dict[str, MetricName]] = {
    "rmse": MetricName(
        "released_rmse_px", "released-script RMSE [px]", f"sqrt of the mean squared error; {_RELEASED_TERMS}"
    ),
    "nll": MetricName("released_nll", "released-script NLL", f"negative log-likelihood; {_RELEASED_TERMS}"),
    "entropy": MetricName(
        "released_entropy", "released-script entropy", f"differential entropy; {_RELEASED_TERMS}"
    ),
}
PER_STEP: Final[dict[str, MetricName]] = {
    "rmse": MetricName(
        PER_STEP_NAMES["rmse"],
        "RMSE per step [px]",
        f"mean ||y - mu|| over I^(D), over the steps with a detection; {_PER_STEP}",
    ),
    "nll": MetricName(PER_STEP_NAMES["nll"], "NLL per step", f"sum of -log p over the targets; {_PER_STEP}"),
    "entropy": MetricName(
        PER_STEP_NAMES["entropy"],
        "entropy per step (log det)",
        f"sum of log det Sigma over the targets (log det, as the paper writes it); {_PER_STEP}",
    ),
}

# ``MethodSummary`` / ``EpisodeResult`` attribute (and results.json / results.csv aggregation) -> names.
AGGREGATIONS: Final[dict[str, dict[str, MetricName]]] = {
    "reference_table": TABLE,
    "paper_episode": PER_STEP,
    "reference_episode": RELEASED,
}


def all_formulas() -> dict[str, str]:
    """Every metric name -> its formula, in report order (``results.json``'s ``metrics`` block)."""
    return {m.key: m.formula for names in AGGREGATIONS.values() for m in names.values()}
