"""The README's example runs as written, and every page it and the docs link to exists."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_readme_example_runs():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    example = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    assert len([line for line in example.splitlines() if line.strip() and not line.startswith("#")]) <= 6
    scope: dict = {}
    exec(compile(example, "README.md", "exec"), scope)
    assert scope["obs"].shape == (13,) and scope["reward"] > 0 and not scope["terminated"]
    assert scope["env"].spec.id == "keepaway_bench/Keepaway-3v2-v1"


def test_every_relative_link_of_the_readme_and_the_docs_exists():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    missing = []
    for page in pages:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text(encoding="utf-8")):
            if "://" not in target and not (page.parent / target).exists():
                missing.append(f"{page.relative_to(ROOT)} -> {target}")
    assert missing == []
    assert len(pages) >= 10  # README and the docs pages it indexes
