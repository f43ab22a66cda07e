"""Field checks of the frozen parameter and config dataclasses.

Every check raises a ``ValueError`` whose message starts with ``OWNER.NAME`` (the class and the field)
and ends with the rejected value, e.g. ``AgentParams.max_step must be a finite number > 0, got -1``.
A ``bool`` is never accepted as a number. Pure stdlib: usable from every layer, ``envs/world`` included.
Import the module as ``check`` (``check.positive("AgentParams", "max_step", self.max_step)``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable
from typing import Any, TypeGuard


def _fail(owner: str, name: str, requirement: str, value: object) -> ValueError:
    return ValueError(f"{owner}.{name} must be {requirement}, got {value!r}")


def _is_number(value: object) -> TypeGuard[float]:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _is_int(value: object) -> TypeGuard[int]:
    return isinstance(value, int) and not isinstance(value, bool)


def positive(owner: str, name: str, value: object) -> None:
    """``value`` is a finite number > 0."""
    if not (_is_number(value) and value > 0):
        raise _fail(owner, name, "a finite number > 0", value)


def non_negative(owner: str, name: str, value: object) -> None:
    """``value`` is a finite number >= 0."""
    if not (_is_number(value) and value >= 0):
        raise _fail(owner, name, "a finite number >= 0", value)


def in_range(
    owner: str,
    name: str,
    value: object,
    low: float,
    high: float,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> None:
    """``value`` is a finite number in ``[low, high]``; ``low_open`` / ``high_open`` exclude the bound."""
    if not (
        _is_number(value)
        and (low < value if low_open else low <= value)
        and (value < high if high_open else value <= high)
    ):
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        raise _fail(owner, name, f"a finite number in {interval}", value)


def probability(owner: str, name: str, value: object) -> None:
    """``value`` is a finite number in ``[0, 1]``."""
    in_range(owner, name, value, 0.0, 1.0)


def int_at_least(owner: str, name: str, value: object, minimum: int, *, at_most: int | None = None) -> None:
    """``value`` is an ``int`` (not a ``bool``) >= ``minimum`` (and <= ``at_most`` when given)."""
    if not (_is_int(value) and value >= minimum and (at_most is None or value <= at_most)):
        bound = f">= {minimum}" if at_most is None else f"in [{minimum}, {at_most}]"
        raise _fail(owner, name, f"an int {bound}", value)


def positive_int(owner: str, name: str, value: object) -> None:
    """``value`` is an ``int`` (not a ``bool``) >= 1."""
    int_at_least(owner, name, value, 1)


def one_of(owner: str, name: str, value: object, choices: Iterable[object]) -> None:
    """``value`` is one of ``choices``."""
    options = tuple(choices)
    if value not in options:
        raise _fail(owner, name, f"one of {options}", value)


def each_field(obj: object, check: Callable[..., None], *names: str, **kwargs: Any) -> None:
    """Run ``check(CLASS, name, obj.name, **kwargs)`` on each named field of ``obj``."""
    owner = type(obj).__name__
    for name in names:
        check(owner, name, getattr(obj, name), **kwargs)


def nested_dataclasses(obj: Any) -> None:
    """Each field of the dataclass ``obj`` whose default is built by a dataclass type holds an instance
    of that type (``WorldParams.agent`` an ``AgentParams``, ...)."""
    for f in dataclasses.fields(obj):
        factory = f.default_factory
        if isinstance(factory, type) and dataclasses.is_dataclass(factory):
            value = getattr(obj, f.name)
            if not isinstance(value, factory):
                raise _fail(type(obj).__name__, f.name, f"a {factory.__name__}", value)


def attention_sizes(obj: Any, *sizes: str) -> None:
    """A transformer config: the ``sizes`` fields > 0, ``dim`` divisible by ``n_heads``, ``dropout`` in
    [0, 1)."""
    each_field(obj, positive, *sizes)
    owner = type(obj).__name__
    if obj.dim % obj.n_heads != 0:
        raise ValueError(f"{owner}.dim={obj.dim} must be divisible by n_heads={obj.n_heads}")
    in_range(owner, "dropout", obj.dropout, 0.0, 1.0, high_open=True)


def chunk_horizons(
    owner: str, n_obs_steps: Any, horizon: Any, n_action_steps: Any, first_executed: int
) -> None:
    """An action-chunking policy's T_o, horizon and T_a are ints >= 1, and the T_a executed actions, which
    start at index ``first_executed`` of the predicted horizon, lie inside it."""
    for name, value in (
        ("n_obs_steps", n_obs_steps),
        ("horizon", horizon),
        ("n_action_steps", n_action_steps),
    ):
        positive_int(owner, name, value)
    if n_action_steps > horizon - first_executed:
        raise ValueError(
            f"{owner}.n_action_steps={n_action_steps} must be <= {horizon - first_executed} "
            f"(horizon={horizon}; the executed actions start at index {first_executed} of it)"
        )
