"""The world model is pure numpy: no torch, lerobot, OpenCV or global-RNG use in envs/world/."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

WORLD = Path(__file__).resolve().parents[3] / "envs" / "world"
FORBIDDEN = {"torch", "lerobot", "cv2", "random", "scipy"}


@pytest.mark.parametrize("path", sorted(WORLD.glob("*.py")), ids=lambda p: p.name)
def test_world_module_imports_only_numpy_and_stdlib(path: Path) -> None:
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""]
        else:
            continue
        for name in names:
            assert name.split(".")[0] not in FORBIDDEN, f"{path.name} imports {name}"


@pytest.mark.parametrize("path", sorted(WORLD.glob("*.py")), ids=lambda p: p.name)
def test_world_module_never_uses_the_global_numpy_rng(path: Path) -> None:
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Attribute):
            inner = node.value
            if isinstance(inner.value, ast.Name) and inner.value.id == "np" and inner.attr == "random":
                assert node.attr in {"Generator", "SeedSequence", "default_rng"}, (
                    f"{path.name}: np.random.{node.attr}"
                )
