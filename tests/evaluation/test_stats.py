"""Student-t quantiles and the episode statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lerobot_matt.evaluation.stats import episode_stat, pooled_interval, t_quantile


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


def test_pooled_interval_with_one_item_per_group_is_the_episode_interval() -> None:
    # With n_g = 1 the ratio variance is s^2 / G, the t interval of the mean.
    values = [3.0, 1.0, 4.0, 1.0, 5.0]
    pooled, plain = pooled_interval([[v] for v in values]), episode_stat(values)
    assert pooled.n_groups == 5
    assert (pooled.ci_low, pooled.ci_high) == (pytest.approx(plain.ci_low), pytest.approx(plain.ci_high))


def test_pooled_interval_by_hand() -> None:
    # Groups {1, 3} and {5} (NaN left out): R = 3, S - R n = (4 - 6, 5 - 3) = (-2, 2); var = 2 * 8 / 9.
    got = pooled_interval([[1.0, 3.0, math.nan], [5.0]])
    half = 12.706204736 * math.sqrt(16.0 / 9.0)
    assert (got.ci_low, got.ci_high) == (pytest.approx(3.0 - half), pytest.approx(3.0 + half))
    assert math.isnan(pooled_interval([[1.0, 2.0]]).ci_low)  # one group: no interval


def test_pooled_interval_covers_with_correlated_items() -> None:
    # Items of a group share a group effect: a per-item interval would cover far less than 95 %.
    rng = np.random.default_rng(0)
    covered = 0
    for _ in range(400):
        groups = [rng.normal(rng.normal(0.0, 1.0), 0.3, size=rng.integers(2, 7)) for _ in range(20)]
        ci = pooled_interval(groups)
        covered += ci.ci_low <= 0.0 <= ci.ci_high
    assert 0.90 <= covered / 400 <= 0.99
