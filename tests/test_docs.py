"""The documentation's shape: a short README, one docs page per topic, and links that resolve.

Relative links (and images) in README.md and docs/*.md must point at files that exist, and a
``#fragment`` into a Markdown file must name one of its headings, with GitHub's anchor rules
(lowercase; punctuation dropped except ``-`` and ``_``; spaces become ``-``; repeats get ``-1``,
``-2``...). Code blocks and inline code are not searched for links.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"
README_MAX_LINES = 250

# The pages the documentation is split into (one per topic).
TOPIC_PAGES = (
    "architecture.md",
    "env.md",
    "experts.md",
    "dataset.md",
    "policy.md",
    "baselines.md",
    "evaluation.md",
    "benchmarks.md",
    "deviations.md",
)

_FENCE = re.compile(r"^\s*(```|~~~)")
_INLINE_CODE = re.compile(r"`+[^`]*`+")
_LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(([^()\s]+(?:\([^()\s]*\))?[^()\s]*)(?:\s+\"[^\"]*\")?\)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
_MD_LINK_TEXT = re.compile(r"!?\[([^\]]*)\]\([^)]*\)")


def doc_files() -> list[Path]:
    return [README, *sorted(DOCS.glob("*.md"))]


def _prose_lines(text: str) -> list[str]:
    """The lines outside fenced code blocks."""
    lines, in_fence = [], False
    for line in text.splitlines():
        if _FENCE.match(line):
            in_fence = not in_fence
            continue
        if not in_fence:
            lines.append(line)
    return lines


def github_anchor(heading: str) -> str:
    """GitHub's anchor of a heading's text."""
    text = _MD_LINK_TEXT.sub(r"\1", heading).strip().lower()
    text = "".join(ch for ch in text if ch.isalnum() or ch in " -_")
    return text.replace(" ", "-")


def anchors_of(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    anchors = set()
    for line in _prose_lines(path.read_text(encoding="utf-8")):
        match = _HEADING.match(line)
        if match is None:
            continue
        base = github_anchor(match.group(2))
        count = seen.get(base, 0)
        seen[base] = count + 1
        anchors.add(base if count == 0 else f"{base}-{count}")
    return anchors


def links_of(path: Path) -> list[str]:
    links = []
    for line in _prose_lines(path.read_text(encoding="utf-8")):
        links.extend(_LINK.findall(_INLINE_CODE.sub("", line)))
    return links


def _is_external(target: str) -> bool:
    return re.match(r"^[a-z][a-z0-9+.-]*:", target, flags=re.IGNORECASE) is not None


def test_github_anchor_rules() -> None:
    assert github_anchor("7. Results on `evaluation_map.png`") == "7-results-on-evaluation_mappng"
    assert github_anchor("8. DAgger rounds (`build-dataset --dagger-policy`)") == (
        "8-dagger-rounds-build-dataset---dagger-policy"
    )
    assert github_anchor("The paper's Table") == "the-papers-table"


def test_readme_is_short() -> None:
    n_lines = len(README.read_text(encoding="utf-8").splitlines())
    assert n_lines <= README_MAX_LINES, f"README.md has {n_lines} lines, at most {README_MAX_LINES}"


@pytest.mark.parametrize("page", TOPIC_PAGES)
def test_topic_page_exists(page: str) -> None:
    assert (DOCS / page).is_file(), f"docs/{page} is missing"


def test_readme_links_every_docs_page() -> None:
    linked = {(README.parent / t.split("#")[0]).resolve() for t in links_of(README) if not _is_external(t)}
    missing = [p.name for p in sorted(DOCS.glob("*.md")) if p.resolve() not in linked]
    assert not missing, f"README.md does not link {missing}"


@pytest.mark.parametrize("doc", doc_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(doc: Path) -> None:
    broken = []
    for target in links_of(doc):
        if _is_external(target):
            continue
        file_part, _, fragment = target.partition("#")
        dest = doc if not file_part else (doc.parent / file_part)
        if not dest.exists():
            broken.append(f"{target} (no such file)")
            continue
        if fragment and dest.suffix == ".md" and fragment not in anchors_of(dest):
            broken.append(f"{target} (no heading with anchor #{fragment})")
    assert not broken, f"{doc.relative_to(ROOT)}: broken links: {broken}"


@pytest.mark.parametrize("doc", doc_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_docs_read_without_the_shared_folder(doc: Path) -> None:
    # The paper's floor plans are passed by path ($MAPS); the docs never name a folder beside the checkout.
    text = doc.read_text(encoding="utf-8")
    assert "../shared" not in text, f"{doc.relative_to(ROOT)} refers to ../shared"
