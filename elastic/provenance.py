"""Provenance for benchmark reports: which machine, which versions, which commit."""

from __future__ import annotations

import datetime as dt
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

PACKAGES = ("elastic", "bezier", "sim")


def machine_info() -> dict[str, Any]:
    """Provenance of a benchmark run: CPU model (``/proc/cpuinfo``), platform, load, Python,
    numpy and OMPL versions, date, git commit and the uncommitted files under ``elastic/``,
    ``bezier/`` and ``sim/`` that the run used."""
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        from elastic.ompl_planner import ompl_version

        ompl_v = ompl_version()
    except ImportError:
        ompl_v = None
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=Path(__file__).resolve().parent,
            check=False,
        ).stdout.strip()
        dirty = subprocess.run(
            [
                "git",
                "status",
                "--porcelain",
                "--untracked-files=no",
                "--",
                "elastic",
                "bezier",
                "sim",
            ],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=Path(__file__).resolve().parent,
            check=False,
        ).stdout.split("\n")
        modified = sorted(line[3:] for line in dirty if line.strip())
    except (OSError, subprocess.SubprocessError):
        commit, modified = "", []
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = None
    return {
        "platform": platform.platform(),
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "load_1min_at_start": load,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "ompl": ompl_v,
        "date": dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        "git_commit": commit or None,
        "git_modified": modified,  # uncommitted package files this run used
    }
