"""What the project's command lines share: one-line usage errors, every default in ``--help``,
and output that ends quietly when its reader goes away (``python -m sim.dynamic | head``).

Exit statuses of every program: 0 success, 1 a contact (``sim.dynamic``) or a failure of the
tool, 2 bad usage (one line on stderr), 130 interrupted by Ctrl-C.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import NoReturn, TextIO

EXIT_OK, EXIT_CONTACT, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """Appends ``(default: X)`` to every option whose help does not already name its default."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if not action.option_strings or action.default is argparse.SUPPRESS:
            return text
        if "default" in text.lower():
            return text
        if isinstance(action.default, bool):  # a switch
            return f"{text} (default: {'on' if action.default else 'off'})"
        return f"{text} (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr (no usage block), exit status 2,
    and whose ``--help`` shows every default."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("formatter_class", DefaultsHelpFormatter)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


class Output:
    """Lines to stdout that stop quietly once the reader has gone (a closed pipe).

    After the first ``BrokenPipeError`` every further line is dropped and stdout is pointed at
    ``/dev/null``, so the interpreter's own flush at exit cannot raise either: the program runs
    to its end and exits with its own status.
    """

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = sys.stdout if stream is None else stream
        self.gone = False

    def __call__(self, line: str = "") -> None:
        if self.gone:
            return
        try:
            print(line, file=self.stream, flush=True)
        except BrokenPipeError:
            self.gone = True
            try:
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, self.stream.fileno())
            except (OSError, ValueError, AttributeError):
                pass  # not a file descriptor (a test's capture): nothing is flushed at exit
