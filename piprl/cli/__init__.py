"""The piprl command line: one subcommand group per part of the data flow."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence


class _Parser(argparse.ArgumentParser):
    """argparse, with a wrong option reported in one line (the option, what is wrong, where the help is)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    from piprl.cli import config, experiments, maps, program, radio, tasks, train

    parser = _Parser(prog="piprl", description=__doc__)
    groups = parser.add_subparsers(dest="group", required=True, metavar="COMMAND")
    for module in (maps, radio, tasks, program, train, experiments, config):
        module.register(groups)
    return parser


def _log_to_stderr() -> None:
    """piprl's notices (a radio map being traced, a cache file rebuilt) as ``piprl: …`` lines on stderr."""
    import logging

    class Stderr(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            print(self.format(record), file=sys.stderr)  # whatever sys.stderr is now (progress bars, tests)

    logger = logging.getLogger("piprl")
    if not any(type(h).__name__ == "Stderr" for h in logger.handlers):
        handler = Stderr()
        handler.setFormatter(logging.Formatter("piprl: %(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command. Input a user can fix (:class:`~piprl.errors.InputError`, and what the operating system
    says of a file or folder) ends with one line and exit code 2 (1 for a program's error); anything else is a
    bug in piprl and shows its traceback (exit code 70)."""
    from piprl.errors import InputError
    from piprl.programs.errors import ProgramError

    args = build_parser().parse_args(argv)
    _log_to_stderr()
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except ProgramError as e:
        print(e, file=sys.stderr)
        return 1
    except BrokenPipeError:  # `piprl config show | head`: the reader has gone, which is no error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so the exit flush fails silently
        return 0
    except InputError as e:
        print(f"piprl: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # a folder that is a file, a disk that is full, a file that may not be read
        where = f"{e.filename}: " if e.filename else ""
        print(f"piprl: error: {where}{e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("piprl: interrupted", file=sys.stderr)
        return 130
    except Exception:
        import traceback

        traceback.print_exc()
        print("piprl: internal error: the traceback above is a bug in piprl, not a fault in your input; please "
              "report it with the command that ran", file=sys.stderr)
        return 70


if __name__ == "__main__":
    sys.exit(main())
