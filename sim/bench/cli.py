"""What the benchmarks' command lines share: comma-separated arguments, one line for bad usage,
the report printed and written.

Bad usage exits 2 with one line on stderr (argparse's ``parser.error``), never a traceback.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sim.bench.report import write_json, write_text


def csv_type(kind: Callable[[str], Any]) -> Callable[[str], tuple]:
    """An argparse ``type``: ``"1,2,3"`` -> ``(kind("1"), kind("2"), kind("3"))``, never empty."""

    def parse(text: str) -> tuple:
        try:
            values = tuple(kind(x.strip()) for x in text.split(",") if x.strip())
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from exc
        if not values:
            raise argparse.ArgumentTypeError(f"{text!r} has no value")
        return values

    parse.__name__ = f"comma-separated {getattr(kind, '__name__', 'value')}s"
    return parse


def command_line(prog: str, argv: list[str] | None) -> str:
    """The command as run: ``prog`` and its arguments (``sys.argv`` when ``argv`` is None)."""
    import sys

    args = sys.argv[1:] if argv is None else list(argv)
    return " ".join([prog, *args])


def publish(out_dir: Path, name: str, text: str, doc: dict[str, Any]) -> None:
    """Print a program's report ``text`` and write it and its document ``doc`` under
    ``out_dir``: ``name.md`` and ``name.json``."""
    print(text)
    write_text(out_dir / f"{name}.md", text)
    write_json(out_dir / f"{name}.json", doc)
