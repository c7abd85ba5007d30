"""The documentation's relative links: every [text](target) in README.md, docs/*.md and the other
READMEs names a file that exists and, with #anchor, a heading of it; and README.md stays short."""

import re
from pathlib import Path

import pytest

from conftest import REPOSITORY

# The pages whose links are checked: README.md, every page of docs/, and the other guides.
PAGES = [
    REPOSITORY / "README.md",
    *sorted((REPOSITORY / "docs").glob("*.md")),
    REPOSITORY / "jobs" / "README.md",
    REPOSITORY / "analysis" / "README.md",
    REPOSITORY / "jobs" / "slurm" / "README.md",
    REPOSITORY / "DEVELOPERS.md",
]
# README.md is the front door, read in five minutes: the rest is in docs/.
README_MAX_LINES = 320

FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
INLINE_CODE = re.compile(r"(`+)(?:(?!\1).)+?\1", re.DOTALL)
# [text](target) or [text](target "title"), the text on one line or across several.
LINK = re.compile(r"(?<!\\)\[([^\]]*)\]\(\s*<?([^)\s>]*)>?(?:\s+\"[^\"]*\")?\s*\)")
HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
EXTERNAL = ("http://", "https://", "mailto:")


def prose(text):
    """`text` without its fenced code blocks (each line left empty, so that line numbers hold)."""
    lines, fence = [], None
    for line in text.split("\n"):
        opened = FENCE.match(line)
        if fence is None and opened:
            fence = opened.group(1)
            lines.append("")
        elif fence is not None:
            if line.strip().startswith(fence[0] * len(fence)) and not line.strip().strip(fence[0]):
                fence = None
            lines.append("")
        else:
            lines.append(line)
    return "\n".join(lines)


def slug(heading):
    """The anchor GitHub gives a heading: its text lowercased, without code marks and
    punctuation but '-' and '_', each space a '-'."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link keeps its text
    text = re.sub(r"[^\w\- ]", "", text.lower())
    return text.replace(" ", "-")


def anchors(path):
    """The anchors of the headings of the markdown file `path`; a repeated heading's get -1, -2."""
    seen, out = {}, set()
    for line in prose(path.read_text(encoding="utf-8")).split("\n"):
        match = HEADING.match(line)
        if not match:
            continue
        base = slug(match.group(2))
        count = seen.get(base, 0)
        seen[base] = count + 1
        out.add(base if count == 0 else f"{base}-{count}")
    return out


def links(path):
    """(line, target) of every markdown link in `path` outside code."""
    text = INLINE_CODE.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), prose(path.read_text(encoding="utf-8")))
    for match in LINK.finditer(text):
        yield text.count("\n", 0, match.start()) + 1, match.group(2)


def broken_links(path):
    """What is wrong with each relative link of `path`, as "FILE:LINE: TARGET: why"."""
    problems = []
    for line, target in links(path):
        if not target or target.startswith(EXTERNAL):
            continue
        file_part, _, anchor = target.partition("#")
        linked = (path.parent / file_part).resolve() if file_part else path
        where = f"{path}:{line}: {target}"
        if not linked.exists():
            problems.append(f"{where}: no such file {linked}")
        elif anchor and linked.suffix == ".md" and anchor not in anchors(linked):
            problems.append(f"{where}: {linked.name} has no heading with the anchor #{anchor}")
        elif anchor and linked.suffix != ".md":
            problems.append(f"{where}: an anchor into {linked.name}, which is not markdown")
    return problems


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPOSITORY)))
def test_every_relative_link_resolves(page):
    assert page.exists(), f"{page} is gone: update PAGES"
    assert broken_links(page) == []


def test_the_pages_link_to_each_other():
    # The checker sees the links the front door relies on (a regex gone wrong would see none).
    targets = {target for _, target in links(REPOSITORY / "README.md")}
    assert {"docs/guide.md", "docs/results.md", "docs/design.md", "jobs/README.md",
            "analysis/README.md", "jobs/slurm/README.md", "DEVELOPERS.md"} <= targets
    assert any("#" in target for page in PAGES for _, target in links(page))


def test_the_readme_is_short():
    lines = (REPOSITORY / "README.md").read_text().count("\n")
    assert lines <= README_MAX_LINES, (
        f"README.md has {lines} lines, more than {README_MAX_LINES}: move the detail to docs/"
    )


def test_the_checker_finds_broken_links(tmp_path):
    (tmp_path / "other.md").write_text("# Other page\n\n## A `code` heading, with: punctuation\n")
    page = tmp_path / "page.md"
    page.write_text(
        "# Page\n\n## Same\n\n## Same\n\n"
        "Fine: [other](other.md), [its heading](other.md#a-code-heading-with-punctuation),\n"
        "[here](#page), [the second](#same-1), [web](https://example.org/x.md#nothing),\n"
        "[split\ntext](other.md#other-page), `[in code](missing.md)`.\n\n"
        "```sh\n[in a block](missing.md)\n# not a heading\n```\n\n"
        "Broken: [gone](missing.md), [no heading](other.md#nowhere),\n"
        "[no anchor here](#not-a-heading), [nor](#same-2).\n"
    )
    problems = broken_links(page)
    assert len(problems) == 4, problems
    assert "page.md:17: missing.md: no such file" in problems[0]
    assert "other.md#nowhere: other.md has no heading with the anchor #nowhere" in problems[1]
    assert "#not-a-heading" in problems[2] and "#same-2" in problems[3]
