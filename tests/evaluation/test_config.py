"""Parsing and validation of the evaluator's configuration."""

from __future__ import annotations

from pathlib import Path

import pytest

from lerobot_matt.evaluation.config import (
    EvaluateConfig,
    EvaluationInputError,
    MethodSpec,
    parse_methods,
    parse_seeds,
)


def test_parse_seeds_ranges_and_lists() -> None:
    assert parse_seeds("57-60") == (57, 58, 59, 60)
    assert parse_seeds("1,5-6, 9") == (1, 5, 6, 9)


@pytest.mark.parametrize("text", ["a-b", "5-3", "1,,2", "-3"])
def test_parse_seeds_rejects_garbage(text: str) -> None:
    with pytest.raises(EvaluationInputError, match="--seeds"):
        parse_seeds(text)


def test_parse_methods_with_and_without_checkpoints() -> None:
    specs = parse_methods("matt_diff=/ckpt/a, frontier,stationary")
    assert specs == (
        MethodSpec("matt_diff", Path("/ckpt/a")),
        MethodSpec("frontier"),
        MethodSpec("stationary"),
    )


@pytest.mark.parametrize(
    ("text", "match"), [("bc=", "no checkpoint path"), ("Bad-Name", "bad method name"), ("", "at least")]
)
def test_parse_methods_rejects_bad_entries(text: str, match: str) -> None:
    with pytest.raises(EvaluationInputError, match=match):
        parse_methods(text)


def _cfg(**kw: object) -> EvaluateConfig:
    base: dict[str, object] = {
        "map_spec": "procedural:1",
        "methods": (MethodSpec("stationary"),),
        "seeds": (1, 2),
    }
    base.update(kw)
    return EvaluateConfig(**base)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"methods": ()}, "methods"),
        ({"methods": (MethodSpec("stationary"), MethodSpec("stationary"))}, "more than once"),
        ({"seeds": ()}, "seeds"),
        ({"seeds": (1, 1)}, "duplicates"),
        ({"protocol": "mine"}, "protocol"),
        ({"max_steps": 0}, "max_steps"),
        ({"workers": 0}, "workers"),
        ({"plot_episode": 2}, "plot_episode"),
    ],
)
def test_config_names_the_bad_field(kw: dict[str, object], field: str) -> None:
    with pytest.raises(EvaluationInputError, match=field):
        _cfg(**kw)
