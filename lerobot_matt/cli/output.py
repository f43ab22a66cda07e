"""What the commands print: an evaluation report (``evaluate``, ``merge-results``) and benchmark results."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from lerobot_matt.evaluation.runner import EvaluationOutput


def print_evaluation_report(command: str, out_dir: Path, produce: Callable[[], EvaluationOutput]) -> int:
    """Run ``produce`` (it writes the report into ``out_dir``), then print results.md and the files written.

    Bad input (``EvaluationInputError``) is printed as ``lerobot-matt COMMAND: error: ...``: exit code 2.
    """
    from lerobot_matt.evaluation.config import EvaluationInputError

    try:
        out = produce()
    except EvaluationInputError as exc:
        print(f"lerobot-matt {command}: error: {exc}", file=sys.stderr)
        return 2
    print((out_dir / "results.md").read_text(encoding="utf-8"))
    for name, path in out.files.items():
        print(f"{name}: {path}")
    return 0


def print_result(result: Mapping[str, Any], as_json: bool, lines: Callable[[], Iterable[str]]) -> None:
    """A benchmark's result: indented JSON with ``--json``, else the human-readable ``lines()``."""
    if as_json:
        print(json.dumps(result, indent=2))
        return
    for line in lines():
        print(line)
