"""``--shard I/N``: a deterministic, disjoint part of a build's episode plan.

Shard ``I`` of ``N`` (0-based) takes the contiguous block of plan indices
``[I * E // N, (I + 1) * E // N)``. Every episode keeps its plan index, so its expert, map and seeds are
derived exactly as in an unsharded build (``plan.make_plan``); the ``N`` blocks cover ``0 .. E - 1``
once each, and merging the shards in shard order gives the unsharded episode order.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_SHARD = re.compile(r"^\s*(-?\d+)\s*/\s*(-?\d+)\s*$")


@dataclass(frozen=True)
class Shard:
    """Shard ``index`` of ``count`` (0 <= index < count)."""

    index: int
    count: int

    def __post_init__(self) -> None:
        for name in ("index", "count"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"Shard.{name} must be an integer, got {value!r}")
        if self.count < 1:
            raise ValueError(f"Shard.count must be >= 1, got {self.count}")
        if not 0 <= self.index < self.count:
            raise ValueError(
                f"Shard.index must satisfy 0 <= index < count ({self.count}), got {self.index} "
                "(shards are numbered from 0)"
            )

    @classmethod
    def parse(cls, text: str) -> Shard:
        """``"I/N"`` -> ``Shard(I, N)``; the error names the flag and the value."""
        match = _SHARD.match(str(text))
        if match is None:
            raise ValueError(f"--shard {text!r}: expected I/N with integers, e.g. 0/4")
        try:
            return cls(int(match.group(1)), int(match.group(2)))
        except ValueError as exc:
            raise ValueError(f"--shard {text!r}: {exc}") from None

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"

    def episode_range(self, episodes: int) -> range:
        """The plan indices of this shard in a build of ``episodes`` episodes."""
        return range(self.index * episodes // self.count, (self.index + 1) * episodes // self.count)


def plan_indices(episodes: int, shard: str | None) -> range:
    """Plan indices a build (``shard`` None: all of them) generates."""
    return range(episodes) if shard is None else Shard.parse(shard).episode_range(episodes)
