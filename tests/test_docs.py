"""The docs: the Python examples of docs/api.md run as they stand, and every page's links resolve in the repository."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"


def test_api_examples_run(tmp_path, monkeypatch, capsys):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) >= 3
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    for block in blocks:
        exec(compile(block, str(DOC), "exec"), scope)  # our own documentation, nothing from outside
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("U1 ") and out[-1] == "True (520, 640, 3)"


ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "results").glob("*/README.md"))]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves_inside_the_repository(page):
    """Markdown links and images of the README, the docs and the results' READMEs name files of this repository;
    nothing points outside it (``../shared`` is a developer's machine, not a user's)."""
    import re

    text = page.read_text()
    assert "../shared" not in text, f"{page.name} points outside the repository"
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+://", target) or target.startswith("#"):
            continue
        path = (page.parent / target.split("#")[0]).resolve()
        assert path.is_relative_to(ROOT) and path.exists(), f"{page.name}: {target} does not resolve"


def test_the_readme_is_a_guide():
    """At most 200 lines, and every command of the command line is in its table."""
    import re

    from piprl.cli import build_parser

    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    groups = build_parser()._subparsers._group_actions[0].choices
    missing = [name for name in groups if not re.search(rf"`piprl {re.escape(name)}\b", text)]
    assert not missing, f"commands the README's table lacks: {missing}"
