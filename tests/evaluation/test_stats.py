"""Student-t quantiles and the episode statistics."""

from __future__ import annotations

import math

import pytest

from lerobot_matt.evaluation.stats import episode_stat, t_quantile


@pytest.mark.parametrize(
    ("df", "expected"),
    [
        (1, 12.706204736),
        (2, 4.302652730),
        (5, 2.570581836),
        (19, 2.093024054),
        (30, 2.042272456),
        (100, 1.983971519),
    ],
)
def test_t_quantile_matches_tables(df: int, expected: float) -> None:
    assert t_quantile(0.975, df) == pytest.approx(expected, abs=1e-7)


def test_t_quantile_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError, match="p must"):
        t_quantile(0.4, 3)
    with pytest.raises(ValueError, match="df must"):
        t_quantile(0.975, 0)


def test_episode_stat_by_hand() -> None:
    # values 1, 2, 3: mean 2, sample std 1, half width t_{0.975, 2} / sqrt(3).
    s = episode_stat([1.0, 2.0, 3.0, math.nan])
    half = 4.302652730 / math.sqrt(3.0)
    assert (s.n, s.mean, s.std) == (3, pytest.approx(2.0), pytest.approx(1.0))
    assert s.ci_low == pytest.approx(2.0 - half) and s.ci_high == pytest.approx(2.0 + half)


def test_episode_stat_degenerate_cases() -> None:
    one = episode_stat([4.0])
    assert one.n == 1 and one.mean == 4.0 and math.isnan(one.std) and math.isnan(one.ci_low)
    assert episode_stat([]).n == 0
