"""The shared field checks: each accepts good values and rejects bad ones naming owner, field and value."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import pytest

from lerobot_matt.envs.world import validation as check


def _rejects(validate: Callable[..., None], value: object, *args: Any, **kwargs: Any) -> None:
    with pytest.raises(ValueError, match=rf"^Owner\.field must be .*, got {re.escape(repr(value))}$"):
        validate("Owner", "field", value, *args, **kwargs)


@pytest.mark.parametrize("value", [1e-9, 1, 7.5])
def test_positive_accepts(value: float) -> None:
    check.positive("Owner", "field", value)


@pytest.mark.parametrize("value", [0, 0.0, -2, math.nan, math.inf, True, "3"])
def test_positive_rejects(value: object) -> None:
    _rejects(check.positive, value)


@pytest.mark.parametrize("value", [0, 0.0, 4.5])
def test_non_negative_accepts(value: float) -> None:
    check.non_negative("Owner", "field", value)


@pytest.mark.parametrize("value", [-1e-9, -3, math.nan, math.inf, False])
def test_non_negative_rejects(value: object) -> None:
    _rejects(check.non_negative, value)


def test_in_range_bounds_are_closed_unless_opened() -> None:
    check.in_range("Owner", "field", 0.0, 0.0, 1.0)
    check.in_range("Owner", "field", 1, 0.0, 1.0)
    check.in_range("Owner", "field", 0.5, 0.0, 1.0, low_open=True, high_open=True)
    _rejects(check.in_range, 0.0, 0.0, 1.0, low_open=True)
    _rejects(check.in_range, 1.0, 0.0, 1.0, high_open=True)
    _rejects(check.in_range, 1.5, 0.0, 1.0)
    _rejects(check.in_range, math.nan, 0.0, 1.0)
    _rejects(check.in_range, True, 0.0, 1.0)


def test_in_range_message_shows_the_interval() -> None:
    with pytest.raises(ValueError, match=r"Owner\.field must be a finite number in \(0, 1\], got 0"):
        check.in_range("Owner", "field", 0, 0.0, 1.0, low_open=True)
    with pytest.raises(ValueError, match=r"in \[0, 1\), got 1"):
        check.in_range("Owner", "field", 1, 0.0, 1.0, high_open=True)


@pytest.mark.parametrize("value", [0, 0.25, 1, 1.0])
def test_probability_accepts(value: float) -> None:
    check.probability("Owner", "field", value)


@pytest.mark.parametrize("value", [-0.01, 1.01, math.nan, True])
def test_probability_rejects(value: object) -> None:
    _rejects(check.probability, value)


def test_int_at_least() -> None:
    check.int_at_least("Owner", "field", 0, 0)
    check.int_at_least("Owner", "field", 16, 1, at_most=16)
    for bad in (-1, 0.0, 1.0, True, False, math.nan, "2"):
        _rejects(check.int_at_least, bad, 0)
    _rejects(check.int_at_least, 17, 1, at_most=16)
    with pytest.raises(ValueError, match=r"Owner\.field must be an int >= 2, got 1"):
        check.int_at_least("Owner", "field", 1, 2)
    with pytest.raises(ValueError, match=r"must be an int in \[1, 16\], got 0"):
        check.int_at_least("Owner", "field", 0, 1, at_most=16)


@pytest.mark.parametrize("value", [1, 128])
def test_positive_int_accepts(value: int) -> None:
    check.positive_int("Owner", "field", value)


@pytest.mark.parametrize("value", [0, -4, 2.0, True, math.nan, None])
def test_positive_int_rejects(value: object) -> None:
    _rejects(check.positive_int, value)


def test_one_of() -> None:
    check.one_of("Owner", "field", "block", ("block", "freeze"))
    with pytest.raises(ValueError, match=r"Owner\.field must be one of \('block', 'freeze'\), got 'bounce'"):
        check.one_of("Owner", "field", "bounce", ["block", "freeze"])


@dataclass(frozen=True)
class _Inner:
    size: int = 1


@dataclass(frozen=True)
class _Outer:
    inner: _Inner = field(default_factory=_Inner)
    rate: float = 0.5
    count: int = 2
    names: tuple[str, ...] = field(default_factory=tuple)


def test_each_field_names_the_class_and_each_field() -> None:
    check.each_field(_Outer(), check.positive, "rate", "count")
    check.each_field(_Outer(), check.int_at_least, "count", minimum=2)
    with pytest.raises(ValueError, match=r"^_Outer\.count must be a finite number > 0, got -1$"):
        check.each_field(_Outer(count=-1), check.positive, "rate", "count")
    with pytest.raises(ValueError, match=r"^_Outer\.count must be an int >= 3, got 2$"):
        check.each_field(_Outer(), check.int_at_least, "count", minimum=3)


def test_nested_dataclasses_checks_fields_built_by_a_dataclass() -> None:
    check.nested_dataclasses(_Outer())
    check.nested_dataclasses(_Outer(names=("x",)))  # a non-dataclass factory is not checked
    with pytest.raises(ValueError, match=r"^_Outer\.inner must be a _Inner, got 3$"):
        check.nested_dataclasses(_Outer(inner=3))  # type: ignore[arg-type]


@dataclass
class _Attention:
    dim: int = 64
    n_heads: int = 4
    n_layers: int = 1
    dropout: float = 0.0


def test_attention_sizes() -> None:
    check.attention_sizes(_Attention(), "dim", "n_heads", "n_layers")
    with pytest.raises(ValueError, match=r"^_Attention\.n_layers must be a finite number > 0, got 0$"):
        check.attention_sizes(_Attention(n_layers=0), "dim", "n_heads", "n_layers")
    with pytest.raises(ValueError, match=r"^_Attention\.dim=66 must be divisible by n_heads=4$"):
        check.attention_sizes(_Attention(dim=66), "dim", "n_heads")
    with pytest.raises(
        ValueError, match=r"^_Attention\.dropout must be a finite number in \[0, 1\), got 1\.0$"
    ):
        check.attention_sizes(_Attention(dropout=1.0), "dim")


def test_chunk_horizons() -> None:
    check.chunk_horizons("Owner", 2, 16, 15, 1)
    with pytest.raises(ValueError, match=r"^Owner\.horizon must be an int >= 1, got 0$"):
        check.chunk_horizons("Owner", 2, 0, 1, 1)
    with pytest.raises(ValueError, match=r"^Owner\.n_obs_steps must be an int >= 1, got True$"):
        check.chunk_horizons("Owner", True, 16, 4, 0)
    with pytest.raises(ValueError, match=r"^Owner\.n_action_steps=16 must be <= 15 \(horizon=16; .* index 1"):
        check.chunk_horizons("Owner", 2, 16, 16, 1)


def test_no_other_module_defines_its_own_check_family() -> None:
    """The copied ``_positive`` / ``_non_negative`` / ... helpers stay gone: this module is the one place."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[3]
    family = {"_positive", "_non_negative", "_in_range", "_probability", "_positive_int", "_int_at_least"}
    offenders = []
    for top in ("envs", "policies", "dataset_builders", "lerobot_matt"):
        for path in (root / top).rglob("*.py"):
            if path.name == "validation.py":
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.FunctionDef) and node.name in family:
                    offenders.append(f"{path.relative_to(root)}:{node.lineno} {node.name}")
    assert not offenders, offenders
