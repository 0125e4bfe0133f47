"""Every document the repository cites is in the repository, and every cited section exists.

The project stands on its own: code, scenes, benchmarks, tests and docs cite the
paper (by its equation numbers) or a page of docs/, and a page by its section:
``docs/rest.md §2``, ``docs/rest.md, section 2`` (a heading ``2. ...``) or
``docs/numerics.md, "Earth pressure switching"`` (a heading that begins so).
Relative links between the pages of docs/ resolve, anchors included.  No text
cites a specification or other document outside the repository.
"""

import re

import pytest

from scenes import ROOT

#: What the repository's text is (tests/data holds stored runs only).
TEXT = [p for pattern in ("avaflow1d/**/*.py", "docs/**/*.md", "docs/*.py", "README.md", "configs/*.toml",
                          "benchmarks/**/*.py", "benchmarks/**/*.c", "tests/*.py", "pyproject.toml")
        for p in sorted(ROOT.glob(pattern))]
#: ``docs/name.md`` followed by what it cites of the page.
CITATION = re.compile(r"docs/([\w./-]+?\.md)(?=[^\w/]|$)(.{0,80})", re.S)
QUOTED = re.compile(r"""^(?:,\s*|\s*\()\(?["“]([^"”]{1,80})["”]""")
NUMBERED = re.compile(r"^(?:,\s*section\s+|,\s*§\s*|\s+§\s*|,\s*)(\d+(?:\.\d+)*)(?=[),.;:\s])")
TABLE = re.compile(r"^,\s*(Table [IVX]+)\b")
#: Ways of citing what is not in the repository.
OUTSIDE = re.compile(r"\bSPEC\b|(?i:the (?:numerical )?specification|steering repo|\bproto/|prototype)")


def headings(page):
    """The headings of a docs page, as plain text."""
    text = (ROOT / "docs" / page).read_text(encoding="utf-8")
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)   # code blocks hold comments, not headings
    return [re.sub(r"[`*_]", "", line.lstrip("#").strip()) for line in text.splitlines()
            if re.match(r"#{1,6} ", line)]


def citations():
    for path in TEXT:
        if path.name == "test_citations.py":   # its examples are not citations
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        for match in CITATION.finditer(text):
            line = text.count("\n", 0, match.start()) + 1
            yield f"{path.relative_to(ROOT)}:{line}", match.group(1), match.group(2)


def check(page, after):
    """What is wrong with a citation of `page` followed by `after` ('' when it resolves)."""
    if not (ROOT / "docs" / page).is_file():
        return f"docs/{page} does not exist"
    heads = headings(page)
    for pattern in (QUOTED, TABLE):
        found = pattern.match(after)
        if found:
            # A title wrapped over lines of a code comment: one line of plain words.
            title = " ".join(re.sub(r"^\s*#:?", "", ln) for ln in found.group(1).splitlines())
            title = re.sub(r"[`*_]", "", " ".join(title.split())).rstrip(".")
            return "" if any(h.startswith(title) for h in heads) else f'docs/{page} has no section "{title}"'
    found = NUMBERED.match(after)
    if found:
        number = found.group(1)
        return "" if any(re.match(rf"{re.escape(number)}\.?\s", h) for h in heads) else \
            f"docs/{page} has no section {number}"
    return ""


def test_every_cited_page_and_section_exists():
    broken = [f"{where}: {problem}" for where, page, after in citations() if (problem := check(page, after))]
    assert broken == []


def test_the_checker_is_not_blind():
    assert check("rest.md", " §2)") == "" and check("rest.md", " §9)") == "docs/rest.md has no section 9"
    assert check("rest.md", ", section 1 of") == ""
    assert check("numerics.md", ', "Earth pressure switching")') == ""
    assert check("numerics.md", ', "Rest at walls")') == ""          # the beginning of a heading
    assert check("numerics.md", ', "No such section")').endswith('has no section "No such section"')
    assert check("nowhere.md", "") == "docs/nowhere.md does not exist"
    assert sum(1 for _ in citations()) > 100


def _slug(heading):
    """The anchor GitHub gives a heading."""
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


LINKS = [(page, target) for page in sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]
         for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text(encoding="utf-8"))
         if not re.match(r"\w+://|mailto:", target)]


@pytest.mark.parametrize("page, target", LINKS, ids=[f"{p.name}->{t}" for p, t in LINKS])
def test_links_between_pages_resolve(page, target):
    name, _, anchor = target.partition("#")
    path = (page.parent / name) if name else page
    assert path.exists(), f"{page.name} links to {target}, which does not exist"
    if anchor and path.suffix == ".md":
        slugs = {_slug(h) for h in headings(str(path.relative_to(ROOT / "docs")))} if path.parent == ROOT / "docs" \
            else set()
        assert anchor in slugs, f"{page.name} links to {target}: no such heading"


#: Every text file but this one (its patterns name what it looks for).
OWN_TEXT = [p for p in TEXT if p.name != "test_citations.py"]


@pytest.mark.parametrize("path", OWN_TEXT, ids=[str(p.relative_to(ROOT)) for p in OWN_TEXT])
def test_no_text_cites_a_document_outside_the_repository(path):
    lines = [f"{i}: {line.strip()}" for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
             if OUTSIDE.search(line)]
    assert lines == []
