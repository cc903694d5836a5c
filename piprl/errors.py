"""The one exception type for what a user can fix; the command line prints it as one line, and anything else as a bug.

Every error that a user's option, setting, file, program or name causes is an :class:`InputError`, whose message
says what is wrong and where (the file and line, the key or the option). ``piprl`` prints such an error alone, on
one line, and exits with 2 (1 for a program's error). Any other exception is piprl's own fault: it keeps its
traceback, followed by a line saying so. The subclasses keep the built-in type they stand for, so code that
catches ``ValueError`` or ``KeyError`` goes on catching them.
"""

from __future__ import annotations


class InputError(Exception):
    """Input a user can fix: an option, a setting, a file, a name. The message is one line naming where."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class BadValue(InputError, ValueError):
    """A value piprl cannot use: an option or setting out of range, a file's content, a folder's state."""


class UnknownName(InputError, KeyError):
    """A map, task, agent or other thing asked for by a name that does not exist."""


class WorkerDied(InputError, RuntimeError):
    """A worker process ended without a result (killed by the operating system, most often for memory): the
    machine's state, which fewer parallel jobs or less beside them fixes; what finished before it is kept."""
