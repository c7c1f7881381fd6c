"""Every "§N" the repository cites names a section of its own task specification, docs/spec.md
(issue 17): a reader of a clone can look up each rule the code says it follows."""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "docs" / "spec.md"
CITATION = re.compile(r"(?:(DESIGN\.md|fidelity\.md)\s+)?§\s?([0-9]+(?:\.[0-9]+)?|[A-Z]\.[0-9]+)")


def spec_sections(text: str) -> set[str]:
    """The citable sections: headings "## 12." / "### 12.1" / "### A.1", and the numbered items of
    §18's checklist as 18.<item>."""
    sections, current = set(), None
    for line in text.splitlines():
        m = re.match(r"#{2,3} (?:Appendix )?([0-9]+(?:\.[0-9]+)?|[A-Z](?:\.[0-9]+)?)\.? ", line)
        if m:
            current = m.group(1)
            sections.add(current)
        elif current == "18" and (item := re.match(r"([0-9]+)\. ", line)):
            sections.add(f"18.{item.group(1)}")
    return sections


def citations(text: str) -> list[str]:
    """The spec sections ``text`` cites (a citation of DESIGN.md's or fidelity.md's own sections is not one)."""
    return [number.rstrip(".") for doc, number in CITATION.findall(text) if not doc]


def test_every_spec_citation_names_a_section_of_docs_spec():
    sections = spec_sections(SPEC.read_text(encoding="utf-8"))
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    unknown = {}
    for name in files:
        path = ROOT / name
        if path.suffix not in (".py", ".md", ".yaml", ".toml", ".cff", ".txt") or not path.is_file():
            continue
        missing = sorted(set(citations(path.read_text(encoding="utf-8"))) - sections)
        if missing:
            unknown[name] = missing
    assert unknown == {}


def test_the_section_reader_and_the_citation_reader():
    text = "## 8. Skills\n### 8.9 Intercept\n## 18. Checklist\n1. **Dash**\n16. **Sarsa**\n## Appendix A. Parameters\n### A.4 x\n"
    assert spec_sections(text) == {"8", "8.9", "18", "18.1", "18.16", "A", "A.4"}
    assert citations("(§8.9, §17 Q7; DESIGN.md §4; fidelity.md §2.5; §18.16.)") == ["8.9", "17", "18.16"]


def test_no_citation_points_outside_the_repository():
    """The design document and the spec's original lie outside a clone: nothing cites them by path."""
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    outside = re.compile(r"DESIGN\.md|\.\./shared|spec/keepaway\.md")
    checked = [name for name in files if name != "tests/test_spec_refs.py" and not name.startswith("results/")
               and (ROOT / name).suffix in (".py", ".md", ".yaml")]
    found = [name for name in checked if outside.search((ROOT / name).read_text(encoding="utf-8"))]
    assert found == []
