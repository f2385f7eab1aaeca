"""``python -m sim.bench.strategies.fabrics_setup``: make the venv the ``fabrics`` strategy runs in.

fabrics pins numpy < 2 and pytest 6.2.5, which conflict with this project, so it gets a venv of
its own: ``--venv PATH``, else ``$FABRICS_VENV``, else ``.venv-fabrics`` in the repository
(git-ignored; :func:`~sim.bench.strategies.fabrics_client.fabrics_venv`). The command makes it
with ``python -m venv``, installs :data:`PINS` with pip (about 850 MB, about 2 minutes: casadi
and llvmlite are most of it), then checks it: it starts the worker, builds a planner for the
paper's arm among one disc and computes one action, and prints the times and the venv's size.
An existing venv with fabrics is only checked (``--force`` makes it again).

Exit status: 0 when the venv works, 1 when making or checking it failed (the last lines of the
failing step's output on stderr), 2 for bad usage.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from sim.bench.strategies.fabrics_client import (
    ENV_VAR,
    FabricsWorker,
    FabricsWorkerError,
    fabrics_venv,
    unavailable,
    venv_python,
)
from sim.bench.strategies.fabrics_wire import setup_message

PINS: tuple[str, ...] = (
    "fabrics==0.10.0",
    "casadi==3.8.2",
    "numpy==1.26.4",
    "forwardkinematics==1.2.3",
    "mpscenes==0.4.6",
)
"""The versions the strategy was written and tuned against (fabrics and what computes its
actions); pip picks the rest of fabrics' dependencies."""


def size_mb(path: Path) -> float:
    """Bytes under ``path`` (files, not following links), in MB."""
    total = sum(p.lstat().st_size for p in path.rglob("*") if p.is_file() and not p.is_symlink())
    return total / 1e6


def _run(cmd: list[str], what: str) -> None:
    """Run ``cmd``; on failure raise SystemExit(1) with the tail of its output."""
    print(f"fabrics_setup: {what}: {' '.join(cmd)}", file=sys.stderr, flush=True)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-15:])
        print(tail, file=sys.stderr)
        print(f"fabrics_setup: {what} failed (exit status {proc.returncode})", file=sys.stderr)
        raise SystemExit(1)


def make_venv(venv: Path, python: str) -> float:
    """Make the venv and install :data:`PINS`; the seconds it took."""
    t0 = time.perf_counter()
    _run([python, "-m", "venv", str(venv)], "making the venv")
    pip = [str(venv_python(venv)), "-m", "pip", "install", "--quiet"]
    _run([*pip, *PINS], "installing fabrics")
    return time.perf_counter() - t0


def check(venv: Path) -> str:
    """Start the worker in ``venv``, build a planner for the paper's arm among one disc and
    compute one action; a line with the times and versions.

    Raises:
        FabricsWorkerError: the worker failed.
    """
    points = [(0, 2.0), (0, 4.0), (0, 6.0), (0, 8.0), (0, 10.0), (1, 3.5), (1, 7.0)]
    setup = setup_message([10.0, 7.0], points, 1, 1.0, 1.0)
    with FabricsWorker(setup, python=venv_python(venv)) as worker:
        q = np.array([np.pi / 2, np.pi / 4])
        action = worker.tick(q, np.zeros(2), q + 0.5, np.array([[-8.0, 8.0, 0.0, -1.0, 1.0]]))
        if not np.isfinite(action.qddot).all() or not np.any(action.qddot):
            raise FabricsWorkerError(f"the check's action is {action.qddot.tolist()}")
        v, build = worker.info["versions"], worker.info["build_seconds"]
        return (
            f"worker started in {worker.start_seconds:.2f} s (build {build:.2f} s), one action "
            f"in {1e3 * action.seconds:.2f} ms; fabrics {v['fabrics']}, casadi {v['casadi']}, "
            f"numpy {v['numpy']}, Python {v['python']}"
        )


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    p = argparse.ArgumentParser(
        prog="python -m sim.bench.strategies.fabrics_setup",
        description=(__doc__ or "").split("\n\n")[0],
    )
    p.add_argument(
        "--venv", type=Path, default=None, help=f"where (default ${ENV_VAR}, else {fabrics_venv()})"
    )
    p.add_argument(
        "--python", default=sys.executable, help="interpreter to make the venv with (default this)"
    )
    p.add_argument("--force", action="store_true", help="remove and make an existing venv again")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point (see the module docstring for the exit status)."""
    args = build_parser().parse_args(argv)
    venv = (args.venv or fabrics_venv()).expanduser().resolve()
    seconds = None
    if args.force and venv.exists():
        if not (venv / "pyvenv.cfg").exists():
            print(
                f"fabrics_setup: {venv} is not a venv (no pyvenv.cfg): not removed", file=sys.stderr
            )
            return 2
        shutil.rmtree(venv)
    if unavailable(venv) is not None:
        if venv.exists() and any(venv.iterdir()):
            print(
                f"fabrics_setup: {venv} exists but has no fabrics venv; --force replaces it",
                file=sys.stderr,
            )
            return 2
        seconds = make_venv(venv, args.python)
    try:
        line = check(venv)
    except FabricsWorkerError as exc:
        print(f"fabrics_setup: the check failed: {exc}", file=sys.stderr)
        return 1
    made = "" if seconds is None else f", made in {seconds:.0f} s"
    print(f"fabrics venv at {venv} ({size_mb(venv):.0f} MB{made})\n{line}")
    if venv != fabrics_venv().expanduser().resolve():
        print(f"the campaign finds it with: export {ENV_VAR}={venv}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
