"""Reading files that come from outside: a size cap, UTF-8, JSON that cannot nest the reader to death, and the
file named in every error."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

MAX_TEXT_BYTES = 64 * 1024 * 1024  # a map, task or state file larger than this is refused unread


class InputFileError(ValueError):
    """A file that cannot be read as what it claims to be; the message names the file (and line)."""

    def __init__(self, path: str | Path, message: str, line: int | None = None):
        where = f"{path}:{line}" if line is not None else str(path)
        super().__init__(f"{where}: {message}")
        self.path, self.line, self.detail = str(path), line, message


def read_text(path: str | Path, max_bytes: int = MAX_TEXT_BYTES) -> str:
    """A regular file's UTF-8 text, at most ``max_bytes``."""
    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, "no such file" if not path.exists() else "not a regular file")
    try:
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as e:
        raise InputFileError(path, f"cannot read the file ({e.strerror or e})") from None
    if len(data) > max_bytes:
        raise InputFileError(path, f"larger than {max_bytes // (1024 * 1024)} MiB")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputFileError(path, f"not UTF-8 text (byte {e.start})") from None


def parse_json(text: str, path: str | Path) -> Any:
    """JSON from text read from ``path``: syntax errors with their line, nesting too deep refused."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise InputFileError(path, f"not valid JSON: {e.msg} at column {e.colno}", line=e.lineno) from None
    except RecursionError:
        raise InputFileError(path, "JSON nested too deeply") from None


def read_json(path: str | Path, max_bytes: int = MAX_TEXT_BYTES) -> Any:
    """A JSON file (see :func:`read_text` and :func:`parse_json`)."""
    return parse_json(read_text(path, max_bytes), path)
