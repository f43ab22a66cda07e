"""One documented block at small size: its table entry, its folder, and what each of its lines did.

The docs' shorthands are read as a reader reads them:

* a standalone ``...`` argument stands for the arguments of the block's first command of the same
  program (and subcommand), the flags given on the line taking the place of theirs;
* an absolute ``/tmp/`` path is a scratch folder: every block runs in a folder of its own, where it
  becomes ``tmp/``.

Anything else a block needs changed to run here (sizes, placeholders such as ``CKPT``, one of two
alternatives written ``a|b``) is a substitution in its table entry, and every substitution must still
find its text in the block, so a doc edit cannot silently leave the test checking something else.
"""

from __future__ import annotations

import re
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .docs_blocks import ROOT
from .docs_programs import CommandFailed, never_run, parse_call, run_call
from .docs_shell import Call

MAPS = (ROOT / ".." / "shared" / "maps").resolve()
# Checkout folders the docs name relative to the checkout (presets, the shipped model, docs scripts).
REPO_LINKS = ("policies", "pretrained", "docs")
ELLIPSIS = "..."


@dataclass(frozen=True)
class Entry:
    """How one block runs here.

    Attributes:
        subs: (text, replacement) pairs applied to the block; each text must occur in it.
        run: False: every line is only checked (``why`` says why).
        parse: regular expressions; a line one of them matches (``re.search``) is only checked (``why``
            says why); each must match a line.
        variants: "parse": lines written with ``...`` (variants of an earlier command, writing into its
            folder) are only checked.
        fixtures: (path in the block's folder, fixture name): a copy of a shared built fixture there.
        env: (variable, value) for the block; a value "@name" is the path of fixture ``name``.
        expect: paths (in the block's folder) the block must have written.
        why: the reason for ``run=False`` / ``parse`` / ``variants``.
    """

    subs: tuple[tuple[str, str], ...] = ()
    run: bool = True
    parse: tuple[str, ...] = ()
    variants: str = "run"
    fixtures: tuple[tuple[str, str], ...] = ()
    env: tuple[tuple[str, str], ...] = ()
    expect: tuple[str, ...] = ()
    why: str = ""

    def __post_init__(self) -> None:
        if (not self.run or self.parse or self.variants != "run") and not self.why:
            raise ValueError("Entry.why must say why lines are only checked, got ''")
        if self.variants not in ("run", "parse"):
            raise ValueError(f"Entry.variants must be 'run' or 'parse', got {self.variants!r}")


def substitute(text: str, subs: tuple[tuple[str, str], ...]) -> str:
    for old, new in subs:
        if old not in text:
            raise AssertionError(f"the substitution {old!r} no longer matches the block: update the table")
        text = text.replace(old, new)
    return text.replace("/tmp/", "tmp/")


def _groups(args: tuple[str, ...]) -> tuple[list[str], list[tuple[str, list[str]]]]:
    """Leading positionals (subcommands), then ``--flag [values...]`` / ``--flag=value`` groups in order
    (a flag may repeat: ``--map A --map B``)."""
    head: list[str] = []
    groups: list[tuple[str, list[str]]] = []
    for arg in args:
        if arg.startswith("--"):
            groups.append((arg.split("=", 1)[0], [arg]))
        elif groups:
            groups[-1][1].append(arg)
        else:
            head.append(arg)
    return head, groups


def expand_ellipsis(call: Call, earlier: Mapping[tuple[str, ...], tuple[str, ...]]) -> Call:
    if ELLIPSIS not in call.args:
        return call
    given_head, given = _groups(tuple(a for a in call.args if a != ELLIPSIS))
    key = (call.program, *given_head)
    if key not in earlier:
        raise CommandFailed(f"{call.line}: `...` but no earlier `{' '.join(key)}` in the block to stand for")
    head, groups = _groups(earlier[key])
    names = {name for name, _ in given}
    merged: list[tuple[str, list[str]]] = []
    for name, tokens in groups:  # a given flag takes the place of the earlier one(s)
        if name not in names:
            merged.append((name, tokens))
        elif not any(n == name for n, _ in merged):
            merged += [g for g in given if g[0] == name]
    merged += [g for g in given if not any(n == g[0] for n, _ in merged)]
    return Call(call.program, (*head, *(a for _, tokens in merged for a in tokens)), call.cwd)


@dataclass
class BlockCalls:
    """The shell handler of one block: expands ``...``, runs or only checks each line, records it."""

    entry: Entry
    earlier: dict[tuple[str, ...], tuple[str, ...]] = field(default_factory=dict)
    lines: list[tuple[str, str]] = field(default_factory=list)  # (line, "run" | "checked")

    def __call__(self, call: Call) -> int:
        variant = ELLIPSIS in call.args
        call = expand_ellipsis(call, self.earlier)
        head, _ = _groups(call.args)
        self.earlier.setdefault((call.program, *head), call.args)
        checked = (
            not self.entry.run
            or never_run(call)
            or any(re.search(p, call.line) for p in self.entry.parse)
            or (variant and self.entry.variants == "parse")
        )
        self.lines.append((call.line, "checked" if checked else "run"))
        return parse_call(call) if checked else run_call(call)

    def unmatched_parse_patterns(self) -> list[str]:
        return [p for p in self.entry.parse if not any(re.search(p, line) for line, _ in self.lines)]


def prepare_folder(folder: Path, entry: Entry, fixtures: Mapping[str, Path]) -> dict[str, str]:
    """Links to the checkout folders, copies of the entry's fixtures; returns the block's env."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in REPO_LINKS:
        (folder / name).symlink_to(ROOT / name)
    for rel, name in entry.fixtures:
        target = folder / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(fixtures[name], target)
    env = {"USER": "tester", "MAPS": str(MAPS)}
    for var, value in entry.env:
        if value.startswith("@"):
            target = folder / "fixtures" / value[1:]
            if not target.exists():
                shutil.copytree(fixtures[value[1:]], target)
            value = str(target.relative_to(folder))
        env[var] = value
    return env
