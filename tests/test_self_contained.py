"""The repository is self-contained: no doc, docstring, comment or message sends a user to a
file outside it, and the docs' relative links resolve."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHECKED = ["README.md", "docs", "src", "scripts", "benchmarks", "configs"]
SUFFIXES = {".md", ".py", ".yaml", ".yml", ".toml", ".txt"}
OUTSIDE = re.compile(
    r"DESIGN\.md|FACTS\.md|STYLE\.md|\bFACTS\b|\.\./shared|shared/data|/work/shared"
)


def checked_files() -> list[Path]:
    files = []
    for name in CHECKED:
        path = ROOT / name
        files += [path] if path.is_file() else sorted(path.rglob("*"))
    return [f for f in files if f.is_file() and f.suffix in SUFFIXES]


def test_nothing_points_outside_the_repository():
    found = [
        f"{f.relative_to(ROOT)}:{i}: {line.strip()}"
        for f in checked_files()
        for i, line in enumerate(f.read_text(errors="replace").splitlines(), 1)
        if OUTSIDE.search(line)
    ]
    assert not found, "references to files outside the repository:\n" + "\n".join(found)


def test_relative_links_of_the_docs_resolve():
    link = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")
    broken = []
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]:
        for target in link.findall(doc.read_text()):
            if re.match(r"[a-z]+:", target) or "." not in target:  # URLs; math such as ](x)
                continue
            if not (doc.parent / target).exists():
                broken.append(f"{doc.relative_to(ROOT)} -> {target}")
    assert not broken, "broken links:\n" + "\n".join(broken)


def test_conventions_page_is_linked_from_the_readme():
    assert "docs/conventions.md" in (ROOT / "README.md").read_text()
    assert (ROOT / "docs" / "conventions.md").is_file()
