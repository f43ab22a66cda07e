"""The mutable world state (owned by the env; see docs/architecture.md for what consumers may read)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_matt.envs.world.targets import TargetNoise


@dataclass
class WorldState:
    """State of one episode.

    Public (docs/architecture.md): ``step, pose, velocity, frozen, collided, known, visits, fov_rays,
    fov_mask, n_targets, target_pos, target_sigma, mu, cov, detected_now, detected, lost_now, ever_detected,
    last_detection_step``. Experts and the dataset builder must never read ``target_pos`` or
    ``target_sigma`` (ground truth).

    ``known``, ``visits`` and ``fov_mask`` are (H, W) views of the padded arrays ``known_padded``,
    ``visits_padded``, ``fov_padded`` (``pad`` extra cells of zeros on each side), so rays and the ego map
    index them without bounds checks.

    Internal bookkeeping that makes a step cheap: ``fov_polygon`` (the visible polygon), ``fov_bbox``
    (the window of ``fov_mask`` that may be set), ``visit_hist`` (number of cells per visit count, for
    the percentile), ``known_count``, and the randomness: ``target_noise`` (per-target generators and
    pre-drawn steps) and ``noise_rng`` (measurement noise).
    """

    step: int
    pose: np.ndarray
    velocity: np.ndarray
    frozen: bool
    collided: bool
    pad: int
    known_padded: np.ndarray
    visits_padded: np.ndarray
    fov_padded: np.ndarray
    fov_rays: np.ndarray
    n_targets: int
    target_pos: np.ndarray
    target_sigma: np.ndarray
    mu: np.ndarray
    cov: np.ndarray
    detected_now: np.ndarray
    detected: np.ndarray
    lost_now: np.ndarray
    ever_detected: np.ndarray
    last_detection_step: np.ndarray
    fov_polygon: np.ndarray
    fov_bbox: tuple[int, int, int, int]
    visit_hist: np.ndarray
    known_count: int
    target_noise: TargetNoise
    noise_rng: np.random.Generator

    @property
    def known(self) -> np.ndarray:
        """(H, W) bool: explored free cells."""
        p = self.pad
        return self.known_padded[p:-p, p:-p]

    @property
    def visits(self) -> np.ndarray:
        """(H, W) int32: how often each cell was inside the FoV."""
        p = self.pad
        return self.visits_padded[p:-p, p:-p]

    @property
    def fov_mask(self) -> np.ndarray:
        """(H, W) bool: cells visible this step."""
        p = self.pad
        return self.fov_padded[p:-p, p:-p]

    @property
    def n_slots(self) -> int:
        return int(self.mu.shape[0])

    @property
    def target_exists(self) -> np.ndarray:
        """(K,) bool: slot j holds a true target (j < n_targets)."""
        return np.arange(self.n_slots) < self.n_targets
