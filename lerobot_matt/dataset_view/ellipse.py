"""Confidence ellipses of the Kalman beliefs (the ``observation.targets`` covariance entries)."""

from __future__ import annotations

import numpy as np

N_SIGMA = 2.0


def covariance(targets: np.ndarray) -> np.ndarray:
    """(..., 5) rows ``mu_x, mu_y, S_xx, S_xy, S_yy`` -> (..., 2, 2) covariance matrices."""
    sxx, sxy, syy = targets[..., 2], targets[..., 3], targets[..., 4]
    return np.stack([np.stack([sxx, sxy], -1), np.stack([sxy, syy], -1)], -2).astype(np.float64)


def ellipse_polyline(mu: np.ndarray, cov: np.ndarray, n_sigma: float = N_SIGMA, n: int = 48) -> np.ndarray:
    """Closed polyline (n + 1, 2) of the ``n_sigma`` ellipse {x : (x-mu)^T cov^-1 (x-mu) = n_sigma^2}."""
    values, vectors = np.linalg.eigh(cov)
    if values.min() < 0:
        raise ValueError(f"covariance is not positive semi-definite: eigenvalues {values}")
    angle = np.linspace(0.0, 2.0 * np.pi, n + 1)
    circle = np.stack([np.cos(angle), np.sin(angle)], -1)
    return np.asarray(mu, dtype=np.float64) + n_sigma * (circle * np.sqrt(values)) @ vectors.T
