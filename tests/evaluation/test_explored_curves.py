"""Explored-over-time curves: the replay of the poses is the env's explored fraction, step for step."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lerobot_matt.evaluation.env_factory import make_eval_env
from lerobot_matt.evaluation.episode_metrics import evaluate_record
from lerobot_matt.evaluation.evaluation_episode import run_evaluation_episode
from lerobot_matt.evaluation.explored_curves import (
    explored_summary,
    format_explored_summary,
    method_curves,
    plot_explored_over_time,
    replay_explored,
)
from lerobot_matt.evaluation.methods import ExpertMethod


@pytest.mark.parametrize("protocol", ["reference", "paper"])
def test_replay_is_the_recorded_explored_fraction(
    make_tiny_map: Callable[[int], Path], protocol: str
) -> None:
    env = make_eval_env(str(make_tiny_map(1)), protocol, 150)
    record = run_evaluation_episode(
        env, ExpertMethod("frontier"), method_name="frontier", seed=3, episode=0, max_steps=150
    )
    base: Any = env.unwrapped
    replayed = replay_explored(record.pose, base.occupancy, base.params)
    np.testing.assert_array_equal(replayed, record.explored)
    assert replayed[-1] > replayed[0]


def test_curves_are_padded_checked_and_summarised(
    make_tiny_map: Callable[[int], Path], tmp_path: Path
) -> None:
    env = make_eval_env(str(make_tiny_map(1)), "reference", 40)
    base: Any = env.unwrapped
    results = []
    for episode, seed in enumerate((3, 4)):
        record = run_evaluation_episode(
            env, ExpertMethod("time"), method_name="time", seed=seed, episode=episode, max_steps=40
        )
        results.append(evaluate_record(record, sigma_bar_px=250.0, cov_cap_px=250.0))
    curves = method_curves("time", results, base.occupancy, base.params, 50, "run")
    assert curves.curves.shape == (2, 51) and curves.seeds == (3, 4)
    # Past the episode's end the curve keeps its last value.
    np.testing.assert_array_equal(curves.curves[:, 41:], np.repeat(curves.curves[:, 40:41], 10, axis=1))
    summary = explored_summary([curves])
    assert list(summary["time"]) == ["50"]  # no summary step reached: the last one
    st = curves.stat_at(40)
    assert st.n == 2 and st.ci_low <= st.mean <= st.ci_high
    assert "| time |" in format_explored_summary(summary)
    png = plot_explored_over_time([curves], tmp_path / "x.png", "t")
    assert png.stat().st_size > 0
    # Replayed on another map the final values disagree with the recorded ones: a loud error.
    other: Any = make_eval_env(str(make_tiny_map(2)), "reference", 40).unwrapped
    with pytest.raises(ValueError, match="run: method 'time' seed 3"):
        method_curves("time", results, other.occupancy, other.params, 50, "run")
