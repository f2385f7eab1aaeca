"""The controller's side of the fabrics worker: where its venv is, and the worker process.

fabrics pins numpy < 2 and pytest 6.2.5, so it lives in a venv of its own (made by
``python -m sim.bench.strategies.fabrics_setup``), found by :func:`fabrics_venv`: the environment
variable :data:`ENV_VAR` if set, else :data:`DEFAULT_VENV` (``.venv-fabrics`` in the repository,
git-ignored). :class:`FabricsWorker` runs
:mod:`~sim.bench.strategies.fabrics_worker` in it and exchanges one request and one answer per
tick (:mod:`~sim.bench.strategies.fabrics_wire`) over its standard input and output.

A worker is closed by :meth:`FabricsWorker.close` (or its context manager, or at the latest when
its owner is garbage collected or the interpreter exits); it also ends by itself when its input
closes, so it never outlives the process that started it. A crash, an error report or silence
beyond the timeout raises :class:`FabricsWorkerError` with the worker's exit status and the tail
of its standard error; it never hangs.
"""

from __future__ import annotations

import json
import os
import select
import subprocess
import tempfile
import time
import weakref
from pathlib import Path
from typing import IO, Any

import numpy as np

from elastic.errors import ElasticError
from sim.bench.strategies import fabrics_wire as wire

ENV_VAR = "FABRICS_VENV"
"""Environment variable naming the fabrics venv (overrides :data:`DEFAULT_VENV`)."""
DEFAULT_VENV = Path(__file__).resolve().parents[3] / ".venv-fabrics"
"""``.venv-fabrics`` in the repository root (for an editable install, the checkout)."""
WORKER = Path(__file__).with_name("fabrics_worker.py")
"""The worker script."""
SETUP_COMMAND = "python -m sim.bench.strategies.fabrics_setup"
STDERR_TAIL = 2000  # characters of the worker's standard error quoted in an error


class FabricsWorkerError(ElasticError):
    """The fabrics worker crashed, reported an error, broke the protocol or timed out."""


def fabrics_venv() -> Path:
    """The fabrics venv: ``$FABRICS_VENV`` if set, else :data:`DEFAULT_VENV`."""
    env = os.environ.get(ENV_VAR)
    return Path(env).expanduser() if env else DEFAULT_VENV


def venv_python(venv: Path) -> Path:
    """The venv's interpreter."""
    return venv / "bin" / "python"


def unavailable(venv: Path | None = None) -> str | None:
    """None when the fabrics venv (default :func:`fabrics_venv`) has an interpreter and the
    ``fabrics`` package, else why not and how to make it (no process is started)."""
    venv = fabrics_venv() if venv is None else venv
    if not venv_python(venv).exists():
        return f"no fabrics venv at {venv}: make it with `{SETUP_COMMAND}` (or set {ENV_VAR})"
    if not list(venv.glob("lib/python*/site-packages/fabrics/__init__.py")):
        return f"the venv at {venv} has no fabrics package: rerun `{SETUP_COMMAND}`"
    return None


def _stop(proc: subprocess.Popen, stderr: IO[bytes]) -> None:
    """End the worker (ask, then kill) and release its pipes; safe to call twice."""
    if proc.poll() is None:
        try:
            assert proc.stdin is not None
            proc.stdin.write(wire.frame(wire.QUIT))
            proc.stdin.flush()
        except (OSError, ValueError):
            pass
        try:
            proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    for stream in (proc.stdin, proc.stdout):
        if stream is not None:
            stream.close()
    stderr.close()


class FabricsWorker:
    """One worker process, built for one setup, answering one request at a time.

    Args:
        setup: :func:`~sim.bench.strategies.fabrics_wire.setup_message`.
        python: the interpreter (default: the fabrics venv's).
        script: the worker script (default :data:`WORKER`; a test double passes its own).
        build_timeout: s to wait for the worker to start and build its planner.
        tick_timeout: s to wait for one answer.

    Attributes:
        info: the worker's ready message (``build_seconds``, ``versions``, ...).
        start_seconds: wall time from starting the process to its ready message (s).

    Raises:
        FabricsWorkerError: the worker could not be started, or failed to build.
    """

    def __init__(
        self,
        setup: dict[str, Any],
        *,
        python: Path | str | None = None,
        script: Path | str = WORKER,
        build_timeout: float = 300.0,
        tick_timeout: float = 30.0,
    ) -> None:
        self.n = len(setup["lengths"])
        self.m = int(setup["n_obstacles"])
        self.n_points = len(setup["points"])
        self.tick_timeout = float(tick_timeout)
        exe = venv_python(fabrics_venv()) if python is None else Path(python)
        self._stderr = tempfile.TemporaryFile()
        t0 = time.perf_counter()
        try:
            proc = subprocess.Popen(
                [str(exe), "-I", str(script)],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=self._stderr,
            )
        except OSError as exc:
            self._stderr.close()
            raise FabricsWorkerError(f"cannot start the fabrics worker {exe}: {exc}") from exc
        self._proc = proc
        self._finalizer = weakref.finalize(self, _stop, proc, self._stderr)
        try:
            self._send(wire.SETUP, wire.encode_json(setup))
            self.info: dict[str, Any] = json.loads(self._receive(wire.READY, build_timeout))
        except BaseException:
            self.close()
            raise
        self.start_seconds = time.perf_counter() - t0

    @property
    def alive(self) -> bool:
        """True while the worker process runs."""
        return self._proc.poll() is None

    @property
    def pid(self) -> int:
        """The worker's process id."""
        return self._proc.pid

    def tick(
        self, q: np.ndarray, qdot: np.ndarray, goal: np.ndarray, obstacles: np.ndarray
    ) -> wire.Action:
        """The planner's action for one tick (``obstacles (M, 5)``: x, y, vx, vy, radius)."""
        self._send(wire.TICK, wire.encode_tick(q, qdot, goal, obstacles))
        return wire.decode_action(self._receive(wire.ACTION, self.tick_timeout), self.n)

    def points(self, q: np.ndarray) -> np.ndarray:
        """``(P, 2)`` the collision points at ``q`` as the worker's planner computes them."""
        self._send(wire.PROBE, wire.encode_floats(q))
        payload = self._receive(wire.POINTS, self.tick_timeout)
        return wire.decode_floats(payload, 2 * self.n_points, "points").reshape(-1, 2)

    def close(self) -> None:
        """Ask the worker to quit (killed after 2 s); idempotent."""
        self._finalizer()

    def __enter__(self) -> FabricsWorker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ the pipes
    def _failure(self, what: str) -> FabricsWorkerError:
        """The error for ``what`` went wrong, with the exit status and standard error (the
        worker is killed first if it still runs)."""
        proc = self._proc
        try:
            status = proc.wait(timeout=1.0)  # a worker that reported an error exits by itself
        except subprocess.TimeoutExpired:
            proc.kill()
            status = proc.wait()
        self._stderr.seek(0)
        tail = self._stderr.read().decode(errors="replace")[-STDERR_TAIL:].strip()
        self.close()
        detail = f"\n--- worker stderr (last {STDERR_TAIL} chars) ---\n{tail}" if tail else ""
        return FabricsWorkerError(
            f"fabrics worker (pid {proc.pid}): {what}; exit status {status}{detail}"
        )

    def _send(self, kind: bytes, payload: bytes) -> None:
        if not self._finalizer.alive:
            raise FabricsWorkerError("the fabrics worker is closed")
        try:
            assert self._proc.stdin is not None
            self._proc.stdin.write(wire.frame(kind, payload))
            self._proc.stdin.flush()
        except (BrokenPipeError, ValueError) as exc:
            raise self._failure(f"cannot send a request ({exc})") from exc

    def _read_exactly(self, k: int, deadline: float) -> bytes:
        assert self._proc.stdout is not None
        fd = self._proc.stdout.fileno()
        chunks, got = [], 0
        while got < k:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                raise self._failure("no answer within the timeout")
            chunk = os.read(fd, k - got)
            if not chunk:
                raise self._failure("it exited (end of its output)")
            chunks.append(chunk)
            got += len(chunk)
        return b"".join(chunks)

    def _receive(self, expected: bytes, timeout: float) -> bytes:
        """The payload of the next answer, which must be of kind ``expected``."""
        deadline = time.monotonic() + timeout
        try:
            kind, payload = wire.read_frame(lambda k: self._read_exactly(k, deadline))
        except wire.WireError as exc:
            raise self._failure(f"protocol error: {exc}") from exc
        if kind == wire.ERROR:
            raise self._failure("it reported an error:\n" + payload.decode(errors="replace"))
        if kind != expected:
            raise self._failure(f"answer of kind {kind!r}, expected {expected!r}")
        return payload
