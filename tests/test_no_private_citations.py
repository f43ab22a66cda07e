"""No tracked (or new, not ignored) text file cites a document that users of the repository do not have.

Code, docs and user-facing output state the fact itself or link docs/deviations.md; they never point
at the project's private specification or study notes.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
THIS_FILE = Path(__file__).resolve().relative_to(ROOT).as_posix()

# Built from pieces so that this file does not match itself.
PATTERNS = (
    re.compile("REFERENCE" + "_SPEC"),
    re.compile("spec" + r" §", re.IGNORECASE),
    re.compile(r"\b" + "spec" + r" (section )?\d+(\.\d+)*", re.IGNORECASE),
    re.compile("notes" + r" §", re.IGNORECASE),
    re.compile(re.escape("../shared/" + "reference")),
)


def tracked_files() -> list[str]:
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=ROOT,
            capture_output=True,
            check=True,
            text=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [name for name in out.split("\0") if name]


def text_of(path: Path) -> str | None:
    """The file's text, or None for a binary (or missing) file."""
    try:
        data = path.read_bytes()
    except OSError:
        return None
    if b"\0" in data[:8192]:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def citations(text: str) -> list[tuple[int, str]]:
    hits = []
    for number, line in enumerate(text.splitlines(), start=1):
        if any(p.search(line) for p in PATTERNS):
            hits.append((number, line.strip()[:120]))
    return hits


def test_patterns_catch_the_citation_forms() -> None:
    for cited in (
        "see REFERENCE" + "_SPEC section 4",
        "(spec" + " §7.3)",
        "spec" + " 8.2.5",
        "the OMPL notes" + " §4",
    ):
        assert citations(cited), cited
    for fine in ("a map spec string", "the spec grammar", "Spectral norm 2"):
        assert not citations(fine), fine


def test_no_tracked_file_cites_private_documents() -> None:
    found = []
    for name in tracked_files():
        if name == THIS_FILE:
            continue
        text = text_of(ROOT / name)
        if text is None:
            continue
        found.extend(f"{name}:{number}: {line}" for number, line in citations(text))
    assert not found, "citations of documents users do not have:\n" + "\n".join(found)
