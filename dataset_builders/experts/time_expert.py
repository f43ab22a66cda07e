"""Time-based hybrid: explore; on a detection, track that target for a fixed interval with the goal
set repeatedly to its mean, then explore again to search for the others."""

from __future__ import annotations

import numpy as np

from .base import EXPLORE, TRACK, Expert
from .expert_view import ExpertView


class TimeExpert(Expert):
    name = "time"
    task = "time-based hybrid"

    def _reset_mode(self) -> None:
        self.target = -1
        self._track_start = 0
        self._last_end: dict[int, int] = {}
        self.n_intervals = 0

    def _act(self, view: ExpertView) -> np.ndarray:
        tp = self.params.time
        lost = self.mode == TRACK and not bool(view.detected[self.target])
        # The interval ends after track_steps, or early when the target was lost (v1 left early too).
        if self.mode == TRACK and (lost or view.step - self._track_start >= tp.track_steps):
            self._last_end[self.target] = view.step
            self.mode, self.target = EXPLORE, -1
            assert self.nav is not None and self.explorer is not None
            self.nav.clear()
            self.explorer.invalidate()
        if self.mode == EXPLORE:
            now = np.asarray(view.detected_now, dtype=bool)
            for j in np.flatnonzero(now):
                end = self._last_end.get(int(j))
                if end is None or view.step - end >= tp.retrack_cooldown:
                    self.target, self._track_start, self.mode = int(j), view.step, TRACK
                    self.n_intervals += 1
                    break
        if self.mode == TRACK:
            # Paper: "goal iteratively set to the mean of the tracked target".
            action, _ = self.track_action(view, self.target, use_viewpoint=False)
            return action
        return self.explore_action(view)
