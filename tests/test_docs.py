"""The documentation a newcomer reads: a short README whose links, and the docs' links, all resolve."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")
PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]


def local_links(page: Path) -> list[str]:
    return [t for t in LINK.findall(page.read_text()) if "://" not in t and not t.startswith("mailto:")]


def test_readme_is_short_and_links_the_docs_pages():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    linked = {Path(t).name for t in local_links(ROOT / "README.md") if t.startswith("docs/")}
    for page in ("cli.md", "gaits.md", "design.md", "results.md", "mujoco.md", "performance.md",
                 "testing.md"):
        assert page in linked, f"README does not link docs/{page}"
    assert "make run" in text and "make test" in text


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_local_link_resolves(page):
    missing = [t for t in local_links(page) if not (page.parent / t).exists()]
    assert not missing, f"{page.relative_to(ROOT)} links to missing files: {missing}"


def test_the_open_source_files_are_there():
    assert "MIT License" in (ROOT / "LICENSE").read_text()
    assert 'license = "MIT"' in (ROOT / "pyproject.toml").read_text()
    citation = (ROOT / "CITATION.cff").read_text()
    assert "cff-version" in citation and "type: report" in citation
