from __future__ import annotations

import numpy as np
import pytest

from lerobot_matt.envs.world import KalmanParams, kalman


def test_prior_reference_and_origin() -> None:
    mu, cov = kalman.prior(KalmanParams(), 6, 1111, 545)
    np.testing.assert_array_equal(mu, np.tile([555.5, 272.5], (6, 1)))
    np.testing.assert_array_equal(cov, np.tile(np.diag([90000.0, 40000.0]), (6, 1, 1)))
    mu0, _ = kalman.prior(KalmanParams(prior_mean="origin"), 3, 100, 100)
    np.testing.assert_array_equal(mu0, np.zeros((3, 2)))


def test_update_equals_the_textbook_formula() -> None:
    rng = np.random.default_rng(0)
    p = KalmanParams(measurement_noise=0.7)
    mu = rng.normal(size=(4, 2)) * 50
    a = rng.normal(size=(4, 2, 2))
    cov = a @ a.transpose(0, 2, 1) + np.eye(2)
    z = rng.normal(size=(2, 2)) * 50
    slots = np.array([1, 3])
    exp_mu, exp_cov = mu.copy(), cov.copy()
    for j, k in enumerate(slots):
        gain = cov[k] @ np.linalg.inv(cov[k] + 0.7 * np.eye(2))
        exp_mu[k] = mu[k] + gain @ (z[j] - mu[k])
        exp_cov[k] = (np.eye(2) - gain) @ cov[k]
    kalman.update(mu, cov, slots, z, p)
    np.testing.assert_allclose(mu, exp_mu, rtol=1e-12)
    np.testing.assert_allclose(cov, exp_cov, rtol=1e-12)


def test_steady_state_while_seen_matches_the_reference() -> None:
    p = KalmanParams()
    mu, cov = kalman.prior(p, 1, 100, 100)
    for _ in range(50):
        kalman.predict(cov, p)
        kalman.update(mu, cov, np.array([0]), np.array([[10.0, 20.0]]), p)
    # The released code's steady state: Pxx ~ 0.2493, Pyy ~ 0.2485 with W_hat = diag(90, 40), R_hat = 0.25 I.
    assert cov[0, 0, 0] == pytest.approx(0.2493, abs=1e-4)
    assert cov[0, 1, 1] == pytest.approx(0.2485, abs=1e-4)
    np.testing.assert_allclose(mu[0], [10.0, 20.0])


def test_predict_adds_w_hat() -> None:
    p = KalmanParams()
    _, cov = kalman.prior(p, 2, 10, 10)
    kalman.predict(cov, p)
    np.testing.assert_array_equal(cov[:, 0, 0], 90090.0)
    np.testing.assert_array_equal(cov[:, 1, 1], 40040.0)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"measurement_noise": 0.0}, "measurement_noise"),
        ({"process_noise": (-1.0, 1.0)}, "process_noise"),
        ({"prior_cov": (0.0, 1.0)}, "prior_cov"),
        ({"prior_mean": "centre"}, "prior_mean"),
        ({"sigma_bar_px": -5.0}, "sigma_bar_px"),
    ],
)
def test_kalman_params_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        KalmanParams(**kwargs)
