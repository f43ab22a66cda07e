"""Value checks shared by the policy configs and the encoder sub-configs.

Each raises ValueError with a message ``<owner>.<field> ...`` naming the config and the field.
"""

from __future__ import annotations

from typing import Any


def require_positive(owner: str, obj: Any, names: tuple[str, ...]) -> None:
    """Every field in ``names`` is > 0."""
    for name in names:
        value = getattr(obj, name)
        if value <= 0:
            raise ValueError(f"{owner}.{name} must be > 0, got {value}")


def check_attention_fields(owner: str, obj: Any, sizes: tuple[str, ...]) -> None:
    """A transformer's sizes: ``sizes`` > 0, ``dim`` divisible by ``n_heads``, ``dropout`` in [0, 1)."""
    require_positive(owner, obj, sizes)
    if obj.dim % obj.n_heads != 0:
        raise ValueError(f"{owner}.dim={obj.dim} must be divisible by n_heads={obj.n_heads}")
    if not 0.0 <= obj.dropout < 1.0:
        raise ValueError(f"{owner}.dropout must be in [0, 1), got {obj.dropout}")


def check_horizons(
    owner: str, n_obs_steps: Any, horizon: Any, n_action_steps: Any, first_executed: int
) -> None:
    """T_o, horizon and T_a are ints >= 1, and the T_a executed actions, which start at index
    ``first_executed`` of the predicted horizon, lie inside it."""
    for name, value in (
        ("n_obs_steps", n_obs_steps),
        ("horizon", horizon),
        ("n_action_steps", n_action_steps),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{owner}.{name} must be an int >= 1, got {value!r}")
    if n_action_steps > horizon - first_executed:
        raise ValueError(
            f"{owner}.n_action_steps={n_action_steps} must be <= {horizon - first_executed} "
            f"(horizon={horizon}; the executed actions start at index {first_executed} of it)"
        )
