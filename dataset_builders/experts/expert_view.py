"""The read-only observation an expert may use: no ground-truth target state, ever.

Experts see the (known) ground-truth occupancy map, the agent's own pose/velocity, its explored and
visited maps, the current FoV and the Kalman beliefs with the detection sets. ``from_world_state``
copies nothing large: arrays are read-only views of the world state's arrays.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


def _ro(a: Any, dtype: Any = None) -> np.ndarray:
    arr = np.asarray(a, dtype=dtype)
    view = arr.view()
    view.flags.writeable = False
    return view


@dataclass(frozen=True)
class ExpertView:
    """Everything an expert may know at one step (all arrays read-only).

    Attributes:
        step: env step counter.
        pose: (3,) x, y [px], theta [rad].
        velocity: (2,) the agent's momentum state [px/step].
        known: (H, W) bool explored free cells.
        visits: (H, W) int how often each cell was inside the FoV.
        fov_mask: (H, W) bool visible region this step.
        mu: (K, 2) Kalman means; cov: (K, 2, 2) Kalman covariances.
        detected: (K,) bool the detected set I^(D); detected_now: (K,) bool I+_t.
        ever_detected: (K,) bool; last_detection_step: (K,) int (-1 = never).
    """

    step: int
    pose: np.ndarray
    velocity: np.ndarray
    known: np.ndarray
    visits: np.ndarray
    fov_mask: np.ndarray
    mu: np.ndarray
    cov: np.ndarray
    detected: np.ndarray
    detected_now: np.ndarray
    ever_detected: np.ndarray
    last_detection_step: np.ndarray

    @classmethod
    def from_world_state(cls, ws: Any) -> ExpertView:
        """Build the view from a ``WorldState`` (reads only agent-side fields; never target_pos/sigma)."""
        return cls(
            step=int(ws.step),
            pose=_ro(ws.pose, np.float64),
            velocity=_ro(ws.velocity, np.float64),
            known=_ro(ws.known, bool),
            visits=_ro(ws.visits),
            fov_mask=_ro(ws.fov_mask, bool),
            mu=_ro(ws.mu, np.float64),
            cov=_ro(ws.cov, np.float64),
            detected=_ro(ws.detected, bool),
            detected_now=_ro(ws.detected_now, bool),
            ever_detected=_ro(ws.ever_detected, bool),
            last_detection_step=_ro(ws.last_detection_step, np.int64),
        )

    @property
    def xy(self) -> np.ndarray:
        return np.asarray(self.pose[:2], dtype=np.float64)

    def logdet(self) -> np.ndarray:
        """(K,) log det Sigma_j per slot (finite for any positive-definite covariance)."""
        sign, ld = np.linalg.slogdet(self.cov)
        return np.where(sign > 0, ld, np.inf)
