import numpy as np

from lerobot_matt.dataset_view.ellipse import covariance, ellipse_polyline


def test_ellipse_points_lie_at_two_sigma() -> None:
    row = np.array([[10.0, 20.0, 9.0, 2.0, 4.0]])
    cov = covariance(row)[0]
    ring = ellipse_polyline(row[0, :2], cov)
    d = ring - row[0, :2]
    mahalanobis = np.sqrt(np.einsum("ni,ij,nj->n", d, np.linalg.inv(cov), d))
    np.testing.assert_allclose(mahalanobis, 2.0, rtol=1e-9)
    np.testing.assert_allclose(ring[0], ring[-1])  # closed
