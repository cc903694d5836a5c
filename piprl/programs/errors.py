"""ProgramError: every problem in a program, with file, line, column, the line itself and a caret."""

from __future__ import annotations

import difflib
from collections.abc import Iterable

from piprl.errors import InputError

SHOWN_CHARS = 100  # of the offending line


class ProgramError(InputError):
    """A program that cannot be parsed, grounded or evaluated.

    Attributes:
        message: what is wrong, without the location.
        file: the program's file name (or ``<string>``).
        line, column: 1-based position, or ``None`` when the problem has no single place.
        source_line: the offending line of the program.
    """

    def __init__(self, message: str, file: str = "<string>", line: int | None = None,
                 column: int | None = None, source_line: str | None = None):
        self.message, self.file, self.line, self.column = message, file, line, column
        self.source_line = source_line
        super().__init__(self.render())

    def render(self) -> str:
        where = self.file if self.line is None else f"{self.file}:{self.line}:{self.column or 1}"
        text = f"{where}: error: {self.message}"
        if self.source_line is not None and self.line is not None:
            line, at = self.source_line.rstrip(), max(0, (self.column or 1) - 1)
            if len(line) > SHOWN_CHARS:  # a window around the column, so a huge line never floods the terminal
                start = max(0, min(at - SHOWN_CHARS // 2, len(line) - SHOWN_CHARS))
                line, at = ("…" if start else "") + line[start:start + SHOWN_CHARS] + "…", at - start + (1 if start
                                                                                                       else 0)
            text += f"\n    {line}\n    {' ' * at}^"
        return text


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest known name, or ``""``."""
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""
