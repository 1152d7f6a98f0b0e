"""Every relative link of the project's Markdown documents resolves.

Checked in README.md, docs/**/*.md and the packages' README files: a link to a file must name a file
or folder of the repository, and a ``#anchor`` (alone, or after a Markdown file) must be the anchor
GitHub makes from one of that document's headings. Pure Python, no network; web links are not
followed.
"""

from __future__ import annotations

import re
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = sorted(
    [ROOT / "README.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "src").glob("*/README.md")]
)

FENCE = re.compile(r"^\s*(```|~~~)")
HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
INLINE_CODE = re.compile(r"(`+)(.+?)\1")
LINK_TARGET = re.compile(r"\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
INLINE_LINK = re.compile(r"!?\[([^\]]*)\]\([^)]*\)")
EXTERNAL = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")  # http:, https:, mailto:, ...


def prose_lines(text: str) -> list[tuple[int, str]]:
    """The document's lines outside fenced code blocks, as (1-based line number, line)."""
    lines, in_fence = [], False
    for number, line in enumerate(text.splitlines(), start=1):
        if FENCE.match(line):
            in_fence = not in_fence
            continue
        if not in_fence:
            lines.append((number, line))
    return lines


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a heading: its rendered text lower-cased, punctuation dropped,
    each space a hyphen (github-slugger's rule)."""
    text = INLINE_CODE.sub(lambda m: m.group(2), heading)
    text = INLINE_LINK.sub(lambda m: m.group(1), text)
    text = re.sub(r"<[^>]+>", "", text)  # inline HTML
    text = re.sub(r"(\*\*|\*)(?=\S)(.+?)(?<=\S)\1", r"\2", text)  # emphasis markers
    text = re.sub(r"(?<!\w)(__|_)(?=\S)(.+?)(?<=\S)\1(?!\w)", r"\2", text)  # not intra-word
    text = text.strip().lower()
    kept = [
        c for c in text
        if c in " -_" or unicodedata.category(c)[0] in "LNM"
    ]
    return "".join(kept).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """Every heading anchor of a Markdown file, with GitHub's -1, -2 suffixes for repeats."""
    seen: dict[str, int] = {}
    result = set()
    for _, line in prose_lines(path.read_text(encoding="utf-8")):
        match = HEADING.match(line)
        if not match:
            continue
        slug = github_slug(match.group(2))
        count = seen.get(slug, 0)
        seen[slug] = count + 1
        result.add(slug if count == 0 else f"{slug}-{count}")
    return result


def links(path: Path) -> list[tuple[int, str]]:
    """Every link target of a Markdown file outside code: (line number, target)."""
    found = []
    for number, line in prose_lines(path.read_text(encoding="utf-8")):
        line = INLINE_CODE.sub("code", line)
        found.extend((number, m.group(1)) for m in LINK_TARGET.finditer(line))
    return found


def broken_links(path: Path, root: Path = ROOT) -> list[str]:
    """Each link of ``path`` that does not resolve (or leaves ``root``), with its line and the reason."""
    problems = []
    for number, target in links(path):
        if EXTERNAL.match(target):
            continue
        file_part, _, anchor = target.partition("#")
        where = f"{path.relative_to(root)}:{number}: {target}"
        linked = (path.parent / file_part).resolve() if file_part else path
        if not linked.exists():
            problems.append(f"{where}: no such file {file_part}")
            continue
        if root not in linked.parents and linked != root:
            problems.append(f"{where}: outside the repository")
            continue
        if anchor:
            if linked.suffix != ".md" or linked.is_dir():
                problems.append(f"{where}: an anchor into a file that is not Markdown")
            elif anchor not in anchors(linked):
                problems.append(f"{where}: no heading with anchor #{anchor} in {linked.relative_to(root)}")
    return problems


def test_the_documents_exist():
    names = {p.relative_to(ROOT).as_posix() for p in DOCUMENTS}
    assert "README.md" in names
    assert any(n.startswith("docs/benchmarks/") for n in names), names


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_resolves(path: Path):
    assert broken_links(path) == []


def test_github_slugs_of_this_readme_s_kinds_of_heading():
    assert github_slug("Composition: `--compose none|controllers|all`") == "composition---compose-nonecontrollersall"
    assert github_slug("Several hosts: `--only`, `--robots`, `--discovery`") == "several-hosts---only---robots---discovery"
    assert github_slug("Tracking: `.venv/bin/python bench/tracking.py`") == "tracking-venvbinpython-benchtrackingpy"
    assert github_slug("`none` at 50 and 100 robots") == "none-at-50-and-100-robots"
    assert github_slug("The issues' goals, measured") == "the-issues-goals-measured"
    assert github_slug("A **bold** [link](x.md) and µs") == "a-bold-link-and-µs"
    assert github_slug("_Emphasis_ keeps snake_case_names") == "emphasis-keeps-snake_case_names"


def test_the_checker_finds_a_broken_anchor_and_file(tmp_path: Path):
    (tmp_path / "a.md").write_text(
        "# Title\n\n## Same\n\n## Same\n\n"
        "[ok](#same-1) [ok](#title) [bad](#nothing) [bad](missing.md) [ok](b.md#there)\n"
        "```\n[in code](#not-checked)\n```\n`[inline](#not-checked)` [web](https://example.com/#x)\n",
        encoding="utf-8",
    )
    (tmp_path / "b.md").write_text("# There\n", encoding="utf-8")
    problems = broken_links(tmp_path / "a.md", root=tmp_path)
    assert len(problems) == 2, problems
    assert "#nothing" in problems[0] and "missing.md" in problems[1]
