"""The documentation's shape: a short README, one docs page per topic, and links that resolve.

Relative links (and images) in README.md and docs/*.md must point at files that exist, and a
``#fragment`` into a Markdown file must name one of its headings, with GitHub's anchor rules
(lowercase; punctuation dropped except ``-`` and ``_``; spaces become ``-``; repeats get ``-1``,
``-2``...). Code blocks and inline code are not searched for links.

Names in inline code must exist too: a repo-relative path (``envs/world/metrics.py``, ``tests/...``,
``lerobot_matt/envs/...`` read through pyproject's package-dir) is a file or folder of the checkout, a
bare ``name.py`` is some file of it, and a dotted ``lerobot_matt.x.y`` (also in code blocks) is an
importable module or one of its attributes; paths written at run time (``outputs/...``, ``$VAR/...``)
and placeholders are exempt.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"
README_MAX_LINES = 150

# The pages the documentation is split into (one per topic).
TOPIC_PAGES = (
    "architecture.md",
    "env.md",
    "experts.md",
    "dataset.md",
    "policy.md",
    "experiments.md",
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


# --- Names in inline code: every repo path and ``lerobot_matt.*`` module the docs name must exist. ---

# Top-level folders of the checkout that the docs name paths under.
_REPO_DIRS = ("envs/", "policies/", "dataset_builders/", "lerobot_matt/", "tests/", "docs/", "pretrained/")
_PATH_SUFFIXES = (".py", ".md", ".json", ".png", ".sh", ".toml")
# pyproject's [tool.setuptools.package-dir]: the installed name of a top-level folder.
_PACKAGE_DIRS = {
    "lerobot_matt/envs/": "envs/",
    "lerobot_matt/policies/": "policies/",
    "lerobot_matt/dataset_builders/": "dataset_builders/",
}
# Paths that are written at run time (or are placeholders), not files of the checkout.
_RUNTIME_PATH_PREFIXES = ("outputs/", "$", "~", "/", "<", "meta/", "training_state/", "checkpoints/")
# Placeholders: a path with a <name> or ... in it is a pattern, not a file.
_PLACEHOLDER = re.compile(r"[<>*{}]|\.\.\.|\b(?:NAME|DIR|USER|OUT|PATH|FILE)\b")
_MODULE = re.compile(r"\blerobot_matt(?:\.[A-Za-z_][A-Za-z0-9_]*)+")


def inline_code_of(path: Path) -> list[str]:
    """The inline-code spans outside fenced code blocks."""
    spans = []
    for line in _prose_lines(path.read_text(encoding="utf-8")):
        spans.extend(m.group(0).strip("`").strip() for m in _INLINE_CODE.finditer(line))
    return spans


def _clean_path_word(word: str) -> str:
    word = word.strip("'\"()[],;")
    if "=" in word:  # --flag=path, VAR=value
        word = word.rsplit("=", 1)[1]
    word = word.split("::", 1)[0]  # pytest node ids
    word = re.sub(r":[0-9,\-]+$", "", word)  # file.py:123
    word = re.sub(r":[A-Za-z_][A-Za-z0-9_.]*$", "", word)  # file.py:symbol
    return word.split("#", 1)[0]


def looks_like_repo_path(word: str) -> bool:
    if "/" not in word or "://" in word:
        return False
    return word.endswith(_PATH_SUFFIXES) or word.startswith(_REPO_DIRS)


def repo_paths_of(path: Path) -> list[tuple[str, tuple[str, ...]]]:
    """(path, folders of the current section's heading) per path-like word in inline code.

    A heading that names a folder (``## Files (under `policies/matt_diff/`)``) makes the paths of its
    section relative to it, as the reader reads them.
    """
    words: list[tuple[str, tuple[str, ...]]] = []
    section: tuple[str, ...] = ()
    for line in _prose_lines(path.read_text(encoding="utf-8")):
        spans = [m.group(0).strip("`").strip() for m in _INLINE_CODE.finditer(line)]
        if _HEADING.match(line):
            section = tuple(s for s in spans if s.endswith("/") and looks_like_repo_path(s))
        for span in spans:
            for raw in span.split():
                word = _clean_path_word(raw)
                if looks_like_repo_path(word):
                    words.append((word, section))
    return words


def _resolves(word: str, doc: Path, section: tuple[str, ...] = ()) -> bool:
    if word.startswith(_RUNTIME_PATH_PREFIXES) or _PLACEHOLDER.search(word):
        return True
    for installed, folder in _PACKAGE_DIRS.items():
        if word.startswith(installed):
            word = folder + word[len(installed) :]
            break
    bases = (ROOT, doc.parent, *(ROOT / s for s in section))
    return any((base / word).exists() for base in bases)


def test_repo_path_detection() -> None:
    assert _clean_path_word("tests/a/test_b.py::test_c") == "tests/a/test_b.py"
    assert _clean_path_word("envs/world/metrics.py:111") == "envs/world/metrics.py"
    assert _clean_path_word("--policy.path=pretrained/matt_diff_cpu") == "pretrained/matt_diff_cpu"
    assert looks_like_repo_path("policies/matt_diff/")
    assert looks_like_repo_path("results/table.md")
    assert not looks_like_repo_path("a/b")
    assert not looks_like_repo_path("view.py")
    assert _resolves("lerobot_matt/envs/world/metrics.py", DOCS / "env.md")
    assert not _resolves("lerobot_matt/evaluation/no_such_module.py", DOCS / "env.md")
    assert _resolves("encoders/performer.py", DOCS / "policy.md", ("policies/matt_diff/",))
    assert not _resolves("encoders/performer.py", DOCS / "policy.md")
    assert _resolves("OUT/dqn_checkpoint.json", DOCS / "baselines.md")


# Names that look like repo paths but are not files of the checkout: the gymnasium id, the file the
# "adding an expert" tutorial creates, and example map paths that stand for any map file.
_NOT_PATHS = {
    "lerobot_matt/Tracking-v0",
    "dataset_builders/experts/patrol_expert.py",
    "maps/plan.png",
}


@pytest.mark.parametrize("doc", doc_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_named_repo_paths_exist(doc: Path) -> None:
    missing = sorted(
        {w for w, section in repo_paths_of(doc) if w not in _NOT_PATHS and not _resolves(w, doc, section)}
    )
    assert not missing, f"{doc.relative_to(ROOT)} names paths that do not exist: {missing}"


def _module_or_attribute_exists(dotted: str) -> bool:
    import importlib
    import importlib.util

    parts = dotted.split(".")
    for n in range(len(parts), 0, -1):
        name = ".".join(parts[:n])
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        if spec is None:
            continue
        if n == len(parts):
            return True
        obj = importlib.import_module(name)
        for attr in parts[n:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def fenced_code_of(path: Path) -> list[str]:
    """The lines inside fenced code blocks."""
    lines, in_fence = [], False
    for line in path.read_text(encoding="utf-8").splitlines():
        if _FENCE.match(line):
            in_fence = not in_fence
        elif in_fence:
            lines.append(line)
    return lines


@pytest.mark.parametrize("doc", doc_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_named_modules_import(doc: Path) -> None:
    # In inline code and in code blocks (``python -m lerobot_matt...``, ``from lerobot_matt... import``).
    names = {m.group(0) for text in inline_code_of(doc) + fenced_code_of(doc) for m in _MODULE.finditer(text)}
    missing = sorted(n for n in names if not _module_or_attribute_exists(n))
    assert not missing, f"{doc.relative_to(ROOT)} names modules/attributes that do not exist: {missing}"


@pytest.mark.parametrize("doc", doc_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_named_python_files_exist(doc: Path) -> None:
    # A bare ``name.py`` must be some file of the checkout (a renamed module leaves it dangling).
    known = {p.name for d in _REPO_DIRS for p in (ROOT / d).rglob("*.py")} | {
        p.name for p in ROOT.glob("*.py")
    }
    bare = {
        w
        for span in inline_code_of(doc)
        for w in (_clean_path_word(raw) for raw in span.split())
        if w.endswith(".py") and "/" not in w and not _PLACEHOLDER.search(w)
    }
    missing = sorted(bare - known)
    assert not missing, f"{doc.relative_to(ROOT)} names Python files that do not exist: {missing}"


def test_module_check_rejects_renamed_names() -> None:
    assert _module_or_attribute_exists("lerobot_matt.evaluation.method_protocol.Method")
    assert _module_or_attribute_exists("lerobot_matt.envs.world.metrics")
    assert not _module_or_attribute_exists("lerobot_matt.evaluation.summary")
    assert not _module_or_attribute_exists("lerobot_matt.policies.matt_diff.observation_features")
    assert not _module_or_attribute_exists("lerobot_matt.evaluation.methods.NoSuchName")
