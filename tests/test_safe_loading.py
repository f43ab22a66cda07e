"""No load path of the package can run code from a file: no pickle-family loads, ``torch.load`` only with
``weights_only=True``, ``np.load`` only with ``allow_pickle=False``, no SB3 ``DQN.load`` (docs/baselines.md,
docs/evaluation.md)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE_DIRS = ("lerobot_matt", "envs", "policies", "dataset_builders")
_PICKLE_MODULES = {"pickle", "cloudpickle", "dill", "joblib", "marshal", "shelve"}
_SB3_LOADERS = {"load_from_zip_file", "json_to_data"}


def _sources() -> list[Path]:
    files = {p.resolve() for d in PACKAGE_DIRS for p in (ROOT / d).rglob("*.py")}
    return sorted(files)


def _keyword(call: ast.Call, name: str) -> object:
    for kw in call.keywords:
        if kw.arg == name and isinstance(kw.value, ast.Constant):
            return kw.value.value
    return None


def unsafe_loads(source: str) -> list[str]:
    """Each call in ``source`` that may unpickle a file, as ``line: text``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Attribute | ast.Name):
            continue
        attr = node.func.attr if isinstance(node.func, ast.Attribute) else node.func.id
        owner = node.func.value if isinstance(node.func, ast.Attribute) else None
        owner_name = owner.id if isinstance(owner, ast.Name) else None
        bad = (
            (owner_name in _PICKLE_MODULES and attr in {"load", "loads", "Unpickler", "open"})
            or (attr == "Unpickler")
            or (
                owner_name in {"torch", "th"}
                and attr == "load"
                and _keyword(node, "weights_only") is not True
            )
            or (
                owner_name in {"np", "numpy"}
                and attr == "load"
                and _keyword(node, "allow_pickle") is not False
            )
            or (owner_name == "DQN" and attr == "load")
            or attr in _SB3_LOADERS
        )
        if bad:
            found.append(f"{node.lineno}: {ast.unparse(node)[:100]}")
    return found


@pytest.mark.parametrize(
    "code",
    [
        "pickle.load(fh)",
        "cloudpickle.loads(b)",
        "torch.load(p)",
        "torch.load(p, weights_only=False)",
        "np.load(p)",
        "DQN.load(p)",
        "load_from_zip_file(p)",
    ],
)
def test_the_check_finds_unsafe_calls(code: str) -> None:
    assert unsafe_loads(code)


def test_the_check_accepts_safe_calls() -> None:
    assert not unsafe_loads(
        "torch.load(p, weights_only=True)\nnp.load(p, allow_pickle=False)\npickle.dumps(x)"
    )


def test_no_unsafe_load_in_the_package() -> None:
    problems = [f"{p.relative_to(ROOT)}:{hit}" for p in _sources() for hit in unsafe_loads(p.read_text())]
    assert not problems, problems
