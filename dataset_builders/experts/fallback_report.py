"""Expert fallbacks of a run: counted per kind, and one warning per run when their rate is abnormal.

Fallbacks (a start or goal snapped to the planning grid, a search that found no path, ...) are routine
on narrow plans, so the navigator logs each at DEBUG only. A run (a build, a benchmark) adds up each
episode's ``Expert.fallback_counts`` here and warns once, naming the first episode whose rate exceeds
``ABNORMAL_RATE`` fallbacks per decision.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Mapping

logger = logging.getLogger(__name__)

ABNORMAL_RATE = 0.01  # more than 1 fallback per 100 decisions


class FallbackReport:
    """Per-kind totals of a run; ``add`` each episode, read ``counts`` (a plain dict) at the end."""

    def __init__(self) -> None:
        self.totals: Counter[str] = Counter()
        self.decisions = 0
        self.warned = False

    def add(self, episode: str, counts: Mapping[str, int], decisions: int) -> None:
        """Add one episode (``episode`` names it in the warning)."""
        self.totals.update(counts)
        self.decisions += decisions
        n = sum(counts.values())
        if not self.warned and decisions > 0 and n > ABNORMAL_RATE * decisions:
            self.warned = True
            kinds = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
            logger.warning(
                "expert fallbacks at an abnormal rate in episode %s: %d in %d decisions (%s); "
                "further episodes are only counted",
                episode,
                n,
                decisions,
                kinds,
            )

    @property
    def counts(self) -> dict[str, int]:
        return dict(sorted(self.totals.items()))
