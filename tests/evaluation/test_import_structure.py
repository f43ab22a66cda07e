"""The method registry and the safety shield do not import each other (no import circle)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import lerobot_matt.evaluation as evaluation

EVALUATION = Path(evaluation.__file__).parent


def _imported_modules(path: Path) -> set[str]:
    """Every module a file imports, at the top or inside a function (relative imports resolved)."""
    package = "lerobot_matt.evaluation"
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parts, base] if base else parts)
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return found


@pytest.mark.parametrize(
    ("importer", "imported"), [("methods", "safety"), ("safety", "methods")], ids=["methods", "safety"]
)
def test_at_most_one_direction(importer: str, imported: str) -> None:
    a = _imported_modules(EVALUATION / f"{importer}.py")
    b = _imported_modules(EVALUATION / f"{imported}.py")
    a_imports_b = f"lerobot_matt.evaluation.{imported}" in a
    b_imports_a = f"lerobot_matt.evaluation.{importer}" in b
    assert not (a_imports_b and b_imports_a), f"{importer}.py and {imported}.py import each other"


def test_safety_does_not_import_the_registry() -> None:
    assert "lerobot_matt.evaluation.methods" not in _imported_modules(EVALUATION / "safety.py")


@pytest.mark.slow
@pytest.mark.parametrize("module", ["lerobot_matt.evaluation.safety", "lerobot_matt.evaluation.methods"])
def test_imports_first_in_a_fresh_interpreter(module: str) -> None:
    proc = subprocess.run(
        [sys.executable, "-c", f"import {module}"], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
