"""Frontier-based exploration expert (pure exploration, never tracks)."""

from __future__ import annotations

import numpy as np

from .base import EXPLORE, Expert
from .expert_view import ExpertView


class FrontierExpert(Expert):
    name = "frontier"
    task = "frontier exploration"

    def _act(self, view: ExpertView) -> np.ndarray:
        self.mode = EXPLORE
        return self.explore_action(view)
