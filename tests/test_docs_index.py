"""Every document under docs/ is listed in docs/README.md, and every link there resolves."""

import re
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_every_document_is_indexed_and_every_link_resolves():
    index = (DOCS / "README.md").read_text()
    links = set(re.findall(r"\]\(([^)#]+\.md)\)", index))
    listed = {(DOCS / link).resolve() for link in links if not link.startswith("../")}
    present = {p.resolve() for p in DOCS.rglob("*.md") if p.name != "README.md"}
    assert present - listed == set(), "not in docs/README.md"
    assert all((DOCS / link).resolve().exists() for link in links)
