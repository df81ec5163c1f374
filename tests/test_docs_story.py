"""One story told by every document: the repository holds its own design document, every link
stays inside it, every command and flag of the CLI is in docs/DESIGN.md, the licence files
match pyproject, and the citation carries the paper's DOI."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest
import tomllib
from ilcrot import cli

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _links(text: str) -> list[str]:
    return re.findall(r"\]\(([^)\s]+)\)", text) + re.findall(r'src="([^"]+)"', text)


@pytest.mark.parametrize("doc", DOCS, ids=[d.name for d in DOCS])
def test_every_relative_link_of_a_document_resolves_inside_the_repository(doc: Path) -> None:
    text = doc.read_text(encoding="utf-8")
    for link in _links(text):
        if re.match(r"[a-z]+:", link) or link.startswith("#"):
            continue
        target = (doc.parent / link.split("#", 1)[0]).resolve()
        assert target.is_relative_to(ROOT), f"{doc.name}: {link} points outside the repository"
        assert target.exists(), f"{doc.name}: {link} does not exist"
    assert not re.search(r"(?<![\w.])(/work/|seed/0)", text), f"{doc.name} points outside the repository"


def test_every_mention_of_the_design_document_points_to_docs_design_md() -> None:
    assert (ROOT / "docs" / "DESIGN.md").is_file()
    files = [ROOT / "README.md", *(ROOT / "python").rglob("*.py")]
    for f in files:
        text = f.read_text(encoding="utf-8")
        for m in re.finditer(r"DESIGN\.md", text):
            assert text[max(0, m.start() - 5):m.start()] == "docs/", \
                f"{f.relative_to(ROOT)}: cites DESIGN.md; the repository's is docs/DESIGN.md"


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = cli.build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_design_md_names_every_command_and_every_flag_of_the_command_line() -> None:
    text = (ROOT / "docs" / "DESIGN.md").read_text(encoding="utf-8")
    block = text.split("## Command line", 1)[1].split("```")[1]
    for name, sub in _subparsers().items():
        line = re.search(rf"^ilcrot {name}\b.*?(?=^ilcrot |\Z)", block, re.DOTALL | re.MULTILINE)
        assert line, f"docs/DESIGN.md: no line for `ilcrot {name}`"
        for action in sub._actions:
            for flag in action.option_strings:
                if flag.startswith("--") and flag != "--help":
                    assert flag in line.group(0), f"docs/DESIGN.md: `ilcrot {name}` lacks {flag}"


def test_the_documents_say_which_command_and_trajectory_give_which_figures() -> None:
    design = (ROOT / "docs" / "DESIGN.md").read_text(encoding="utf-8")
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "### Which command runs what" in design
    for text in (design, readme):
        assert "paper_trajectory()" in text and "learned" in text and "--config" in text
    assert "docs/DESIGN.md#which-command-runs-what" in readme


def test_licence_files_match_pyproject_and_the_citation_has_the_papers_doi() -> None:
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    licence = meta["license"]["text"] if isinstance(meta["license"], dict) else meta["license"]
    assert licence == "MIT OR Apache-2.0"
    top = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert "LICENSE-MIT" in top and "LICENSE-APACHE" in top
    assert "Permission is hereby granted" in (ROOT / "LICENSE-MIT").read_text(encoding="utf-8")
    assert "Apache License" in (ROOT / "LICENSE-APACHE").read_text(encoding="utf-8")
    cff = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    assert f'license: "{licence}"' in cff
    assert "10.48550/arXiv.2511.01256" in cff and "10.48550/arXiv.2511.01256" in (ROOT / "README.md").read_text(encoding="utf-8")
