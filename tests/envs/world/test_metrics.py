"""The metric formulas against values computed by hand (paper section 5.1 and the released eval code)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from lerobot_matt.envs.world import metrics as M

LOG_2PI = math.log(2 * math.pi)


@pytest.fixture
def make_step() -> Callable[..., dict[str, np.ndarray]]:
    """Factory for one timestep with K slots: every slot exists unless told, identity covariances."""

    def _make(k: int = 4, **overrides: np.ndarray) -> dict[str, np.ndarray]:
        step = {
            "target_pos": np.zeros((k, 2)),
            "exists": np.ones(k, dtype=bool),
            "mu": np.zeros((k, 2)),
            "cov": np.tile(np.eye(2), (k, 1, 1)),
            "detected": np.zeros(k, dtype=bool),
        }
        step.update({key: np.asarray(value) for key, value in overrides.items()})
        return step

    return _make


def test_step_metrics_one_detected_gaussian_by_hand(make_step: Callable[..., dict[str, np.ndarray]]) -> None:
    # Sigma = [[4, 1], [1, 2]], d = (1, 2): det = 7, Sigma^-1 = [[2, -1], [-1, 4]] / 7,
    # d' Sigma^-1 d = (2 - 4 + 16) / 7 = 2, so -log N = (2 + log 7) / 2 + log 2 pi.
    step = make_step(
        k=1,
        target_pos=[[11.0, 22.0]],
        mu=[[10.0, 20.0]],
        cov=[[[4.0, 1.0], [1.0, 2.0]]],
        detected=[True],
    )
    m = M.step_metrics(**step, sigma_bar_px=100.0)
    assert m.n_detected == 1
    assert m.rmse == pytest.approx(math.sqrt(5.0))
    assert m.nll == pytest.approx(0.5 * (2.0 + math.log(7.0)) + LOG_2PI)
    assert m.entropy == pytest.approx(math.log(7.0))


def test_step_metrics_undetected_use_origin_and_sigma_bar(
    make_step: Callable[..., dict[str, np.ndarray]],
) -> None:
    # Undetected target at (30, 40), Sigma_bar = 10^2 I: d' S^-1 d = 2500 / 100 = 25, log det = 4 log 10.
    # The third slot does not exist and must be ignored even though its row is NaN and "detected".
    step = make_step(
        k=3,
        target_pos=[[30.0, 40.0], [3.0, 4.0], [np.nan, np.nan]],
        mu=[[999.0, 999.0], [0.0, 0.0], [0.0, 0.0]],
        exists=[True, True, False],
        detected=[False, True, True],
    )
    m = M.step_metrics(**step, sigma_bar_px=10.0)
    undetected_nll = 0.5 * (25.0 + 4 * math.log(10.0)) + LOG_2PI
    detected_nll = 0.5 * 25.0 + LOG_2PI  # identity covariance, d = (3, 4)
    assert m.n_detected == 1
    assert m.rmse == pytest.approx(5.0)
    assert m.nll == pytest.approx(undetected_nll + detected_nll)
    assert m.entropy == pytest.approx(4 * math.log(10.0) + 0.0)


def test_step_metrics_nothing_detected_gives_nan_rmse(
    make_step: Callable[..., dict[str, np.ndarray]],
) -> None:
    m = M.step_metrics(**make_step(k=2, target_pos=[[0.0, 0.0], [0.0, 0.0]]), sigma_bar_px=2.0)
    assert math.isnan(m.rmse)
    assert m.n_detected == 0
    # Two undetected targets at the origin: NLL = 2 * (log det(4 I) / 2 + log 2 pi).
    assert m.nll == pytest.approx(2 * (0.5 * math.log(16.0) + LOG_2PI))
    assert m.entropy == pytest.approx(2 * math.log(16.0))


def test_step_metrics_rmse_is_mean_of_norms(make_step: Callable[..., dict[str, np.ndarray]]) -> None:
    # Errors of norm 3 and 5: the paper's formula gives 4 (sqrt of the mean square would be sqrt(17)).
    step = make_step(k=2, target_pos=[[3.0, 0.0], [0.0, 5.0]], detected=[True, True])
    assert M.step_metrics(**step, sigma_bar_px=1.0).rmse == pytest.approx(4.0)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_step_metrics_rejects_bad_sigma_bar(
    make_step: Callable[..., dict[str, np.ndarray]], bad: float
) -> None:
    with pytest.raises(ValueError, match="sigma_bar_px"):
        M.step_metrics(**make_step(), sigma_bar_px=bad)


def test_step_metrics_rejects_singular_detected_cov(make_step: Callable[..., dict[str, np.ndarray]]) -> None:
    step = make_step(k=1, cov=np.zeros((1, 2, 2)), detected=[True])
    with pytest.raises(ValueError, match=r"cov\[0\]"):
        M.step_metrics(**step, sigma_bar_px=1.0)


def test_step_metrics_rejects_mismatched_slots(make_step: Callable[..., dict[str, np.ndarray]]) -> None:
    step = make_step(k=3)
    step["detected"] = np.zeros(2, dtype=bool)
    with pytest.raises(ValueError, match="same number of slots"):
        M.step_metrics(**step, sigma_bar_px=1.0)


def _random_episode(rng: np.random.Generator, t: int, k: int) -> dict[str, np.ndarray]:
    a = rng.uniform(0.1, 50.0, (t, k, 2, 2))
    cov = a @ np.swapaxes(a, -1, -2) + 0.1 * np.eye(2)
    exists = np.broadcast_to(rng.random(k) < 0.7, (t, k)).copy()
    pos = rng.uniform(0.0, 500.0, (t, k, 2))
    pos[~exists] = np.nan
    return {
        "target_pos": pos,
        "exists": exists,
        "mu": pos + rng.normal(0.0, 20.0, (t, k, 2)),
        "cov": cov,
        "detected": rng.random((t, k)) < 0.4,
    }


def test_batch_step_metrics_equals_per_step() -> None:
    ep = _random_episode(np.random.default_rng(3), t=40, k=6)
    batch = M.batch_step_metrics(**ep, sigma_bar_px=300.0)
    for t in range(40):
        one = M.step_metrics(**{key: value[t] for key, value in ep.items()}, sigma_bar_px=300.0)
        assert one.n_detected == batch.n_detected[t]
        np.testing.assert_allclose(
            [one.rmse, one.nll, one.entropy], [batch.rmse[t], batch.nll[t], batch.entropy[t]], rtol=1e-12
        )


def test_step_metrics_is_faster_than_the_vectorised_form(
    make_step: Callable[..., dict[str, np.ndarray]],
) -> None:
    # The env calls it every step. A ratio measured in the same run is robust to a loaded machine
    # (measured ~8x; a regression to numpy-per-slot code would bring it to ~1x).
    import timeit

    step = make_step(k=6, detected=[True, False, True, False, False, False])
    batch = {key: value[None] for key, value in step.items()}
    scalar = min(timeit.repeat(lambda: M.step_metrics(**step, sigma_bar_px=300.0), number=2000, repeat=3))
    vector = min(
        timeit.repeat(lambda: M.batch_step_metrics(**batch, sigma_bar_px=300.0), number=2000, repeat=3)
    )
    assert scalar * 2.0 < vector


def test_reference_terms_by_hand_and_clipping() -> None:
    # Slot 0: diagonal S = diag(4, 1), d = (2, 1): d' S^-1 d = 1 + 1 = 2, log det = log 4.
    # Slot 1: prior-like S = diag(90000, 40000) clipped to diag(62500, 40000) with the cap 250 px.
    # Slot 2: degenerate S = 0 clipped to (1e-3)^2 I. Slot 3 does not exist.
    pos = np.array([[12.0, 21.0], [100.0, 0.0], [0.0, 0.0], [np.nan, np.nan]])
    mu = np.array([[10.0, 20.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    cov = np.zeros((4, 2, 2))
    cov[0] = np.diag([4.0, 1.0])
    cov[1] = np.diag([90000.0, 40000.0])
    exists = np.array([True, True, True, False])
    r = M.reference_step_terms(pos, exists, mu, cov)
    jitter = 1e-9
    ld0 = math.log(4 + jitter) + math.log(1 + jitter)
    assert r.sq_error[0] == pytest.approx(5.0)
    assert r.nll[0] == pytest.approx(0.5 * (4 / (4 + jitter) + 1 / (1 + jitter) + ld0) + LOG_2PI)
    assert r.entropy[0] == pytest.approx(math.log(2 * math.pi * math.e) + 0.5 * ld0)
    ld1 = math.log(62500.0 + jitter) + math.log(40000.0 + jitter)
    assert r.nll[1] == pytest.approx(0.5 * (100.0**2 / 62500.0 + ld1) + LOG_2PI)
    assert r.entropy[1] == pytest.approx(math.log(2 * math.pi * math.e) + 0.5 * ld1)
    assert r.entropy[2] == pytest.approx(math.log(2 * math.pi * math.e) + math.log(1e-6 + jitter))
    assert np.isnan([r.sq_error[3], r.nll[3], r.entropy[3]]).all()


def test_reference_terms_match_eigh_clipping_for_rotated_covariances() -> None:
    rng = np.random.default_rng(7)
    a = rng.normal(0.0, 200.0, (200, 2, 2))
    cov = a @ np.swapaxes(a, -1, -2)
    pos = rng.normal(0.0, 300.0, (200, 2))
    mu = rng.normal(0.0, 300.0, (200, 2))
    r = M.reference_step_terms(pos, np.ones(200, dtype=bool), mu, cov, cov_cap_px=250.0)
    lam, vec = np.linalg.eigh(cov)
    lam = np.clip(lam, 1e-6, 250.0**2)
    s = vec @ (lam[..., None] * np.swapaxes(vec, -1, -2)) + 1e-9 * np.eye(2)
    d = pos - mu
    maha = np.einsum("ni,nij,nj->n", d, np.linalg.inv(s), d)
    logdet = np.linalg.slogdet(s)[1]
    np.testing.assert_allclose(r.nll, 0.5 * (maha + logdet) + LOG_2PI, rtol=1e-9)
    np.testing.assert_allclose(r.entropy, 0.5 * np.linalg.slogdet(2 * math.pi * math.e * s)[1], rtol=1e-9)


def test_never_detected_prior_entropy_matches_reference() -> None:
    # The reference prior P0 = diag(90000, 40000) grows by Q = diag(90, 40) per step; the released
    # evaluation reports an average entropy of 13.823 for a never-detected target over an episode.
    t = np.arange(1001.0)
    cov = np.zeros((1001, 1, 2, 2))
    cov[:, 0, 0, 0] = 90000.0 + 90.0 * t
    cov[:, 0, 1, 1] = 40000.0 + 40.0 * t
    terms = M.reference_step_terms(
        np.zeros((1001, 1, 2)), np.ones((1001, 1), bool), np.zeros((1001, 1, 2)), cov
    )
    assert M.reference_target_averages(terms, np.ones(1, bool)).entropy[0] == pytest.approx(13.823, abs=5e-4)


def _terms(sq: list[list[float]], nll: list[list[float]], ent: list[list[float]]) -> M.ReferenceTerms:
    return M.ReferenceTerms(sq_error=np.array(sq), nll=np.array(nll), entropy=np.array(ent))


def test_reference_aggregation_of_a_tiny_episode_by_hand() -> None:
    # Two timesteps, three slots; slot 2 does not exist. Slot 0 squared errors 9 and 16 -> rmse sqrt(12.5).
    # A NaN term (slot 1, t = 1) is dropped from that target's average, as in the reference notebook.
    terms = _terms(
        sq=[[9.0, 4.0, 1.0], [16.0, np.nan, 1.0]],
        nll=[[1.0, 10.0, 5.0], [3.0, np.nan, 5.0]],
        ent=[[2.0, 12.0, 5.0], [4.0, np.nan, 5.0]],
    )
    avg = M.reference_target_averages(terms, np.array([True, True, False]))
    np.testing.assert_allclose(avg.rmse, [math.sqrt(12.5), 2.0])
    np.testing.assert_allclose(avg.nll, [2.0, 10.0])
    np.testing.assert_allclose(avg.entropy, [3.0, 12.0])
    # The eval scripts' per-episode average pools the (t, k) pairs instead: (9 + 4 + 16) / 3.
    ep = M.reference_episode_means(terms, np.array([True, True, False]))
    assert ep["rmse"] == pytest.approx(math.sqrt(29.0 / 3.0))
    assert ep["nll"] == pytest.approx(14.0 / 3.0)


def test_pool_targets_uses_population_std_and_counts_targets() -> None:
    ep1 = M.TargetAverages(rmse=np.array([1.0, 3.0]), nll=np.array([1.0, 1.0]), entropy=np.array([0.0, 2.0]))
    ep2 = M.TargetAverages(rmse=np.array([5.0]), nll=np.array([4.0]), entropy=np.array([4.0]))
    table = M.pool_targets([ep1, ep2])
    assert table["rmse"].n == 3
    assert table["rmse"].mean == pytest.approx(3.0)
    assert table["rmse"].std == pytest.approx(math.sqrt(8.0 / 3.0))  # ddof 0: ((4 + 0 + 4) / 3) ** 0.5
    assert table["nll"].mean == pytest.approx(2.0)
    assert table["entropy"].std == pytest.approx(math.sqrt(8.0 / 3.0))


def test_paper_episode_means_skip_steps_without_detection() -> None:
    series = M.EpisodeSeries(
        rmse=np.array([np.nan, 2.0, 4.0, np.nan]),
        nll=np.array([1.0, 2.0, 3.0, 6.0]),
        entropy=np.array([4.0, 4.0, 4.0, 0.0]),
        n_detected=np.array([0, 1, 1, 0]),
    )
    means = M.paper_episode_means(series)
    assert means == {"rmse": pytest.approx(3.0), "nll": pytest.approx(3.0), "entropy": pytest.approx(3.0)}
    never = M.EpisodeSeries(
        rmse=np.full(2, np.nan), nll=np.ones(2), entropy=np.ones(2), n_detected=np.zeros(2, np.int64)
    )
    assert math.isnan(M.paper_episode_means(never)["rmse"])


def test_summarize_sample_std_and_empty() -> None:
    s = M.summarize([1.0, 2.0, 3.0, np.nan], ddof=1)
    assert (s.mean, s.std, s.n) == (pytest.approx(2.0), pytest.approx(1.0), 3)
    empty = M.summarize([np.nan])
    assert empty.n == 0 and math.isnan(empty.mean)
    with pytest.raises(ValueError, match="ddof"):
        M.summarize([1.0], ddof=2)
