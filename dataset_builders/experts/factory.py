"""``make_expert(name)``: "frontier", "uncertainty" or "time"."""

from __future__ import annotations

from .base import Expert
from .frontier_expert import FrontierExpert
from .params import ExpertParams
from .time_expert import TimeExpert
from .uncertainty_expert import UncertaintyExpert

EXPERTS: dict[str, type[Expert]] = {
    FrontierExpert.name: FrontierExpert,
    UncertaintyExpert.name: UncertaintyExpert,
    TimeExpert.name: TimeExpert,
}


def make_expert(name: str, params: ExpertParams | None = None) -> Expert:
    """Build an expert by name; raises ``ValueError`` naming the valid choices."""
    if name not in EXPERTS:
        raise ValueError(f"expert name must be one of {sorted(EXPERTS)}, got {name!r}")
    return EXPERTS[name](params)
