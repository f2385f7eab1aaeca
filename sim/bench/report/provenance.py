"""Provenance of a benchmark run: which machine, which versions, which commit (written once).

Every benchmark stores :func:`machine_info` in its JSON and writes :func:`machine_line` in its
Markdown report, so any number can be traced to the machine, its load and the code that made it.
"""

from __future__ import annotations

import datetime as dt
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

PACKAGES: tuple[str, ...] = ("elastic", "bezier", "sim")
"""The project's packages: their uncommitted files are listed with the commit."""

_ROOT = Path(__file__).resolve().parents[3]  # the checkout holding elastic/, bezier/, sim/


def _cpu_model() -> str:
    """The CPU model from ``/proc/cpuinfo`` (Linux), else ``platform.processor()``."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _git(*args: str) -> str | None:
    """``git args`` in the checkout: its stdout, or None when git or the checkout is missing."""
    try:
        done = subprocess.run(
            ["git", *args], capture_output=True, text=True, timeout=5, cwd=_ROOT, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def _version(distribution: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None


def machine_info() -> dict[str, Any]:
    """Provenance of this run, JSON-ready.

    Keys: ``platform``, ``cpu`` (model), ``cpu_count``, ``load_1min_at_start`` (None where the OS
    has no load average), ``python``, ``numpy``, ``ompl`` (None when not installed), ``date``
    (local, ISO 8601), ``git_commit`` (short hash, None outside a git checkout) and
    ``git_modified``: the uncommitted (modified or untracked) files under :data:`PACKAGES` that
    the run used.
    """
    commit = (_git("rev-parse", "--short", "HEAD") or "").strip()
    status = _git("status", "--porcelain", "--untracked-files=all", "--", *PACKAGES) or ""
    try:
        load: float | None = os.getloadavg()[0]
    except (OSError, AttributeError):
        load = None
    return {
        "platform": platform.platform(),
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "load_1min_at_start": load,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "ompl": _version("ompl"),
        "date": dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        "git_commit": commit or None,
        "git_modified": sorted(line[3:] for line in status.splitlines() if line.strip()),
    }


def machine_line(info: dict[str, Any]) -> str:
    """One sentence of :func:`machine_info` for a report: machine, load, versions, commit."""
    load = info.get("load_1min_at_start")
    modified = info.get("git_modified") or []
    return (
        f"Machine: {info['cpu']} ({info['cpu_count']} CPUs, 1-min load "
        f"{'-' if load is None else f'{load:.2f}'} at start), {info['platform']}; Python "
        f"{info['python']}, numpy {info['numpy']}, OMPL {info['ompl'] or 'not installed'}; "
        f"{info['date']}, commit {info['git_commit']}"
        + (f" with uncommitted {', '.join(modified)}" if modified else "")
        + "."
    )
