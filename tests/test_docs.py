"""The Python examples of docs/api.md run as they stand, in order, in a fresh folder."""

from __future__ import annotations

import re
from pathlib import Path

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
