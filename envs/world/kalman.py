"""Kalman filters of all K slots at once (position-only state, A = H = I, known data association)."""

from __future__ import annotations

import numpy as np

from lerobot_matt.envs.world.params import KalmanParams


def prior(params: KalmanParams, n_slots: int, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """(mu (K, 2), cov (K, 2, 2)) of the prior of every slot."""
    if params.prior_mean == "map_centre":
        m = np.array([width / 2, height / 2])
    else:
        m = np.zeros(2)
    mu = np.tile(m, (n_slots, 1))
    cov = np.zeros((n_slots, 2, 2))
    cov[:, 0, 0], cov[:, 1, 1] = params.prior_cov
    return mu, cov


def predict(cov: np.ndarray, params: KalmanParams) -> None:
    """In place: Sigma += W_hat for every slot (the mean is unchanged since A = I)."""
    cov[:, 0, 0] += params.process_noise[0]
    cov[:, 1, 1] += params.process_noise[1]


def update(mu: np.ndarray, cov: np.ndarray, slots: np.ndarray, z: np.ndarray, params: KalmanParams) -> None:
    """In place: standard-form update ``K = P (P + R)^-1, mu += K (z - mu), P = (I - K) P`` of ``slots``."""
    if slots.size == 0:
        return
    p = cov[slots]
    s = p.copy()
    s[:, 0, 0] += params.measurement_noise
    s[:, 1, 1] += params.measurement_noise
    det = s[:, 0, 0] * s[:, 1, 1] - s[:, 0, 1] * s[:, 1, 0]
    s_inv = np.empty_like(s)
    s_inv[:, 0, 0], s_inv[:, 1, 1] = s[:, 1, 1] / det, s[:, 0, 0] / det
    s_inv[:, 0, 1], s_inv[:, 1, 0] = -s[:, 0, 1] / det, -s[:, 1, 0] / det
    gain = p @ s_inv
    innov = z - mu[slots]
    mu[slots] += np.einsum("kij,kj->ki", gain, innov)
    eye = np.eye(2)[None]
    cov[slots] = (eye - gain) @ p
