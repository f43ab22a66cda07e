"""The command blocks of README.md and docs/*.md, read from the files at test time.

A block is a fenced code block tagged ``bash`` (or ``sh`` / ``shell`` / ``console``). It is identified by
its file and the heading it sits under, plus its position among that heading's blocks when there are
several (``docs/policy.md > 7. Results on `evaluation_map.png` [2]``), never by a line number, so that
editing the text above a block does not rename it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COMMAND_LANGUAGES = ("bash", "sh", "shell", "console")
_FENCE = re.compile(r"^\s*(```|~~~)\s*([A-Za-z0-9_+-]*)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
# A line of an untagged block that reads like a command: it must be tagged bash to be checked.
_COMMAND_LINE = re.compile(r"^\s*(?:\$ )?(?:lerobot-|make |python |pip |accelerate |\.venv/bin/)")


@dataclass(frozen=True)
class Block:
    doc: str  # path relative to the checkout, e.g. "docs/scaling.md"
    heading: str  # the heading above the block, as written
    position: int  # 1-based among the command blocks under that heading
    language: str
    text: str

    @property
    def key(self) -> str:
        return f"{self.doc} > {self.heading}" + (f" [{self.position}]" if self.position > 1 else "")


def doc_files() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def fenced_blocks(path: Path) -> list[Block]:
    """Every fenced block of ``path`` (any language) with its heading; positions count per language
    group (command blocks among command blocks)."""
    blocks: list[Block] = []
    heading, counts = "", dict[str, int]()
    lines = path.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        fence = _FENCE.match(lines[i])
        if fence is None:
            match = _HEADING.match(lines[i])
            if match is not None:
                heading, counts = match.group(2), dict[str, int]()
            i += 1
            continue
        end = i + 1
        while end < len(lines) and not lines[end].strip().startswith(fence.group(1)):
            end += 1
        language = fence.group(2).lower()
        group = "command" if language in COMMAND_LANGUAGES else language
        counts[group] = counts.get(group, 0) + 1
        doc = path.relative_to(ROOT).as_posix()
        blocks.append(Block(doc, heading, counts[group], language, "\n".join(lines[i + 1 : end]) + "\n"))
        i = end + 1
    return blocks


def command_blocks() -> list[Block]:
    return [b for p in doc_files() for b in fenced_blocks(p) if b.language in COMMAND_LANGUAGES]


def untagged_command_lines() -> list[str]:
    """``key: line`` for lines of untagged blocks that look like commands (they would go unchecked)."""
    found = []
    for path in doc_files():
        for block in fenced_blocks(path):
            if block.language in ("", "text"):
                found += [
                    f"{block.key}: {line}" for line in block.text.splitlines() if _COMMAND_LINE.match(line)
                ]
    return found
