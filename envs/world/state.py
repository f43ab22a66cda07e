"""The mutable world state (owned by the env; see docs/CONTRACT.md for what consumers may read)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_matt.envs.world.targets import TargetNoise

# ``WorldState.ego_src`` packs per cell: bit 0 free, bit 1 known, bit 2 in the FoV, visits << VISIT_SHIFT,
# and is padded by ``ego_pad`` cells of zeros, so one gather without bounds checks gives all 4 channels.
CODE_FREE = 1
CODE_KNOWN = 2
CODE_FOV = 4
VISIT_SHIFT = 3


@dataclass
class WorldState:
    """State of one episode.

    Public (CONTRACT.md): ``step, pose, velocity, frozen, collided, known, visits, fov_rays, fov_mask,
    n_targets, target_pos, target_sigma, mu, cov, detected_now, detected, lost_now, ever_detected,
    last_detection_step``. Experts and the dataset builder must never read ``target_pos`` or
    ``target_sigma`` (ground truth).

    Internal bookkeeping that makes a step cheap: ``fov_polygon`` (the visible polygon), ``fov_bbox``
    (the window of ``fov_mask`` that may be set), ``ego_src`` / ``ego_pad`` (the packed, padded source of
    the ego map), ``visit_hist`` (number of cells per visit count, for the percentile), ``known_count``,
    and the randomness: ``target_noise`` (per-target generators and pre-drawn steps) and ``noise_rng``
    (measurement noise).
    """

    step: int
    pose: np.ndarray
    velocity: np.ndarray
    frozen: bool
    collided: bool
    known: np.ndarray
    visits: np.ndarray
    fov_rays: np.ndarray
    fov_mask: np.ndarray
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
    ego_src: np.ndarray
    ego_pad: int
    visit_hist: np.ndarray
    known_count: int
    target_noise: TargetNoise
    noise_rng: np.random.Generator

    @property
    def n_slots(self) -> int:
        return int(self.mu.shape[0])

    @property
    def target_exists(self) -> np.ndarray:
        """(K,) bool: slot j holds a true target (j < n_targets)."""
        return np.arange(self.n_slots) < self.n_targets
