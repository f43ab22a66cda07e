"""Uncertainty-based hybrid: explore while every detected target is certain, else track the most
uncertain one, j* = argmax_{j in I^(D)} log det Sigma_j, via a viewpoint that sees its mean."""

from __future__ import annotations

import numpy as np

from .base import EXPLORE, TRACK, Expert
from .expert_view import ExpertView


class UncertaintyExpert(Expert):
    name = "uncertainty"
    task = "uncertainty-based hybrid"

    def _reset_mode(self) -> None:
        self.target = -1
        self._track_start = 0
        self._ignore_until: dict[int, int] = {}
        self.n_give_ups = 0

    def _act(self, view: ExpertView) -> np.ndarray:
        up = self.params.uncertainty
        logdet = view.logdet()
        detected = np.asarray(view.detected, dtype=bool)
        if self.mode == TRACK:
            j = self.target
            if bool(view.detected_now[j]) and logdet[j] < up.logdet_release:
                self._to_explore()
            elif view.step - self._track_start >= up.max_track_steps:
                # v1 gave up after REACQ_MAX_STEPS without re-detection; we ignore it for a while.
                self._ignore_until[j] = view.step + up.give_up_cooldown
                self.n_give_ups += 1
                self._to_explore()
        if self.mode == EXPLORE:
            eligible = detected & (logdet > up.logdet_threshold)
            for j, until in self._ignore_until.items():
                if view.step < until:
                    eligible[j] = False
            if eligible.any():
                self.target = int(np.argmax(np.where(eligible, logdet, -np.inf)))
                self._track_start = view.step
                self.mode = TRACK
        if self.mode == TRACK:
            j = self.target
            if not detected[j]:
                # Lost (its mean was in view, the target was not): searching is exploration's job.
                self._to_explore()
            else:
                action, _ = self.track_action(view, j, use_viewpoint=True)
                return action
        return self.explore_action(view)

    def _to_explore(self) -> None:
        self.mode = EXPLORE
        self.target = -1
        assert self.nav is not None and self.explorer is not None
        self.nav.clear()
        self.explorer.invalidate()
