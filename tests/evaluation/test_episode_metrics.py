"""A tiny hand-made episode through evaluate_record -> summarize_method -> write_results."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from lerobot_matt.evaluation.episode_metrics import evaluate_record
from lerobot_matt.evaluation.evaluation_record import EvaluationRecord
from lerobot_matt.evaluation.method_summary import summarize_method
from lerobot_matt.evaluation.writers import write_results

LOG_2PI = math.log(2 * math.pi)
PRIOR = np.diag([90000.0, 40000.0])


def make_record(seed: int = 1, episode: int = 0) -> EvaluationRecord:
    """T = 4 timesteps (3 steps), K = 3 slots; slots 0 and 1 hold targets, slot 2 is empty.

    Slot 0 (true (10, 20)) is detected at t = 2, 3 with mu = (11, 20), Sigma = I; before that it holds the
    prior (100, 100). Slot 1 (true (30, 40)) is never detected. The agent moves 5 px, waits (hitting a
    wall), moves 5 px.
    """
    t, k = 4, 3
    pos = np.full((t, k, 2), np.nan)
    pos[:, 0] = (10.0, 20.0)
    pos[:, 1] = (30.0, 40.0)
    exists = np.tile([True, True, False], (t, 1))
    mu = np.full((t, k, 2), 100.0)
    mu[2:, 0] = (11.0, 20.0)
    cov = np.tile(PRIOR, (t, k, 1, 1))
    cov[2:, 0] = np.eye(2)
    det = np.zeros((t, k), dtype=bool)
    det[2:, 0] = True
    return EvaluationRecord(
        method="m",
        seed=seed,
        episode=episode,
        target_pos=pos,
        exists=exists,
        mu=mu,
        cov=cov,
        detected=det,
        detected_now=det.copy(),
        pose=np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 0.0], [6.0, 8.0, 0.0]]),
        collided=np.array([False, False, True, False]),
        frozen=np.zeros(t, dtype=bool),
        explored=np.array([0.1, 0.2, 0.3, 0.4]),
        reward=np.zeros(t),
        terminated=False,
        truncated=True,
        wall_s=0.5,
    )


def test_behaviour_metrics_by_hand() -> None:
    b = evaluate_record(make_record(), sigma_bar_px=10.0).behaviour
    assert b["detected_fraction"] == pytest.approx(2 / 8)  # 2 updates over 4 steps x 2 targets
    assert b["tracked_fraction"] == pytest.approx(2 / 8)
    assert b["targets_ever_detected"] == 1 and b["targets_ever_detected_fraction"] == pytest.approx(0.5)
    assert b["first_detection_step"] == 2
    assert b["explored_fraction"] == pytest.approx(0.4)
    assert b["collisions"] == 1 and b["collision_freeze"] == 0 and math.isnan(b["freeze_step"])
    assert b["path_length"] == pytest.approx(10.0)
    assert b["episode_steps"] == 3


def test_paper_and_reference_metrics_by_hand() -> None:
    r = evaluate_record(make_record(), sigma_bar_px=10.0)
    und0 = 0.5 * (5.0 + 4 * math.log(10.0)) + LOG_2PI  # slot 0 undetected: |y|^2 / 100 = 5
    und1 = 0.5 * (25.0 + 4 * math.log(10.0)) + LOG_2PI  # slot 1: (900 + 1600) / 100 = 25
    det0 = 0.5 * 1.0 + LOG_2PI  # slot 0 detected: d = (-1, 0), Sigma = I
    assert r.paper["rmse"] == pytest.approx(1.0)
    assert r.paper["nll"] == pytest.approx((2 * (und0 + und1) + 2 * (det0 + und1)) / 4)
    np.testing.assert_allclose(r.nll_paper, [und0 + und1, und0 + und1, det0 + und1, det0 + und1])
    # Reference per-target RMSE over all 4 timesteps: slot 0 squared errors 90^2 + 80^2 twice and 1 twice.
    np.testing.assert_allclose(r.reference_targets.rmse, [math.sqrt((2 * 14500 + 2) / 4), math.sqrt(8500.0)])
    assert r.reference_episode["rmse"] == pytest.approx(math.sqrt((2 * 14500 + 2 + 4 * 8500) / 8))
    assert r.n_targets == 2


def test_summary_pools_targets_and_writes_tables(tmp_path: Path) -> None:
    results = [evaluate_record(make_record(seed=s, episode=i), 10.0) for i, s in enumerate((5, 6))]
    summary = summarize_method("m", results)
    a, b = math.sqrt((2 * 14500 + 2) / 4), math.sqrt(8500.0)
    table = summary.reference_table["rmse"]
    assert table.n == 4 and summary.n_targets == 4 and summary.targets_ever_detected == 2
    assert table.mean == pytest.approx((a + b) / 2)
    assert table.std == pytest.approx(abs(a - b) / 2)  # population std of [a, b, a, b]
    assert summary.paper["rmse"].mean == pytest.approx(1.0) and summary.paper["rmse"].std == pytest.approx(
        0.0
    )
    assert summary.seeds == (5, 6)

    meta = {"map": "x.png", "protocol": "reference", "n_episodes": 2, "seeds_text": "5, 6", "max_steps": 3}
    files = write_results(tmp_path, [summary], results, meta)
    md = files["md"].read_text()
    # Both episodes hold the same two targets: the episode-level interval has width 0.
    ci = summary.reference_table_ci["rmse"]
    assert ci.n_groups == 2 and ci.ci_low == pytest.approx(table.mean) == pytest.approx(ci.ci_high)
    assert f"| m | 4 | {table.mean:.3f} ± {table.std:.3f} [{ci.ci_low:.3f}, {ci.ci_high:.3f}] |" in md
    assert "2 / 4" in md
    rows = list(csv.DictReader(files["csv"].open()))
    ref = next(r for r in rows if r["aggregation"] == "reference_table" and r["metric"] == "table_rmse_px")
    assert float(ref["mean"]) == pytest.approx(table.mean) and ref["n"] == "4"
    assert float(ref["ci_low"]) == pytest.approx(ci.ci_low)
    payload = json.loads(files["json"].read_text())
    assert payload["methods"][0]["reference_table"]["table_rmse_px"]["n"] == 4
    assert payload["methods"][0]["reference_table"]["table_rmse_px"]["ci_high"] == pytest.approx(ci.ci_high)
    assert payload["methods"][0]["targets_ever_detected"] == 2
    assert payload["episodes"][0]["freeze_step"] is None  # NaN is written as null
    assert len(list(csv.DictReader(files["episodes_csv"].open()))) == 2


def test_every_file_names_each_metric_for_its_formula(tmp_path: Path) -> None:
    """The hand-made episode of ``test_paper_and_reference_metrics_by_hand`` in every written file: the
    Table's per-target terms and the paper's per-step formulas under their own names, with the values
    worked out by hand (docs/evaluation.md, "What is reported")."""
    results = [evaluate_record(make_record(seed=s, episode=i), 10.0) for i, s in enumerate((5, 6))]
    meta = {"map": "x.png", "protocol": "reference", "n_episodes": 2, "seeds_text": "5, 6", "max_steps": 3}
    files = write_results(tmp_path, [summarize_method("m", results)], results, meta)
    table_rmse = (math.sqrt((2 * 14500 + 2) / 4) + math.sqrt(8500.0)) / 2  # per target over all steps
    released_rmse = math.sqrt((2 * 14500 + 2 + 4 * 8500) / 8)  # over the episode's (t, k) pairs
    per_step_rmse = 1.0  # ||y - mu|| = 1 on the two steps with a detection

    rows = {(r["aggregation"], r["metric"]): float(r["mean"]) for r in csv.DictReader(files["csv"].open())}
    assert rows[("reference_table", "table_rmse_px")] == pytest.approx(table_rmse)
    assert rows[("paper_episode", "rmse_per_step_px")] == pytest.approx(per_step_rmse)
    assert rows[("reference_episode", "released_rmse_px")] == pytest.approx(released_rmse)
    assert not {"rmse", "nll", "entropy"} & {metric for _, metric in rows}

    episode = next(csv.DictReader(files["episodes_csv"].open()))
    assert float(episode["rmse_per_step_px"]) == pytest.approx(per_step_rmse)
    assert float(episode["released_rmse_px"]) == pytest.approx(released_rmse)
    assert {"nll_per_step", "entropy_per_step", "released_nll", "released_entropy"} <= set(episode)

    payload = json.loads(files["json"].read_text())
    assert payload["format_version"] == 2
    method = payload["methods"][0]
    assert method["reference_table"]["table_rmse_px"]["mean"] == pytest.approx(table_rmse)
    assert method["paper_episode"]["rmse_per_step_px"]["mean"] == pytest.approx(per_step_rmse)
    assert set(method["reference_table"]) == {"table_rmse_px", "table_nll", "table_entropy"}
    assert "as the authors computed the paper's Table" in payload["metrics"]["table_rmse_px"]
    assert "the paper's per-step formula" in payload["metrics"]["rmse_per_step_px"]

    md = files["md"].read_text()
    for header in ("| Method | N | Table RMSE [px] | Table NLL | Table entropy |", "RMSE per step [px]"):
        assert header in md
    assert f"| m | 2 | {per_step_rmse:.3f} ± 0.000 [" in md


def test_summarize_rejects_foreign_episodes() -> None:
    r = evaluate_record(make_record(), 10.0)
    with pytest.raises(ValueError, match="got episodes of"):
        summarize_method("other", [r])
