"""The Makefile's evaluation episodes are the Python constants, and ``make reproduce`` uses them."""

from __future__ import annotations

import re
from pathlib import Path

from lerobot_matt.envs.presets import REFERENCE_EPISODE_STEPS, REFERENCE_EVAL_SEEDS
from lerobot_matt.evaluation.config import parse_seeds

MAKEFILE = Path(__file__).resolve().parents[1] / "Makefile"


def _variables() -> dict[str, str]:
    text = MAKEFILE.read_text(encoding="utf-8")
    return {
        m["name"]: m["value"].strip() for m in re.finditer(r"^(?P<name>\w+) \?= (?P<value>.*)$", text, re.M)
    }


def test_eval_seeds_and_steps_equal_the_python_constants() -> None:
    variables = _variables()
    assert parse_seeds(variables["EVAL_SEEDS"]) == REFERENCE_EVAL_SEEDS
    assert int(variables["EVAL_STEPS"]) == REFERENCE_EPISODE_STEPS


def test_the_evaluation_recipe_reads_the_variables() -> None:
    text = MAKEFILE.read_text(encoding="utf-8")
    evaluate = [line for line in text.splitlines() if "--methods $(METHODS)" in line]
    assert evaluate, "no evaluate command in the Makefile"
    for line in evaluate:
        assert "--seeds $(EVAL_SEEDS)" in line and "--max-steps $(EVAL_STEPS)" in line
    assert "57-76" not in text.replace("EVAL_SEEDS ?= 57-76", "")
