"""Where an asynchronous plan runs: a worker thread or a worker process beside the control loop.

Both workers serve one :class:`~elastic.control.planning.PlanRequest` at a time with
:func:`~elastic.control.planning.run_plan` and keep only the newest request: one submitted while
another is running waits for it (a planner cannot be interrupted), and replaces any request
still waiting, which is never run. Both are started on construction and stopped by
:meth:`close` (idempotent); nothing they start outlives ``close``. The process warms its planners
(:mod:`elastic.control.warm`) before it serves, and its constructor returns once it has, so its
first request is served as fast as the others.

- :class:`ThreadWorker`: a daemon thread. Requests and outcomes are shared objects (no
  copies). It shares the interpreter's lock (GIL) with the control loop: a planner that holds it
  delays the loop by up to the switch interval (``sys.getswitchinterval()``, 5 ms) or by the
  length of one long call into compiled code that does not release it. ``close`` waits for a
  running plan to end.
- :class:`ProcessWorker`: one forked process, requests and outcomes pickled through a pipe. It
  shares nothing with the loop but the CPU cores. ``close`` terminates it at once, even
  mid-plan. The child ignores SIGINT (Ctrl-C is the parent's to handle) and ends when the
  parent's end of the pipe closes. Fork needs a POSIX system. Forking beside other threads (a
  Rerun recording's) is safe here because the child runs only the planners (numpy, whose
  OpenBLAS re-initialises at fork) and never touches what those threads hold; Python 3.12's
  warning about it is silenced for this fork only.

Why a process by default (measured on the project's 2-core machine while other jobs kept it at
a load of about 11, so the absolute numbers are inflated; the comparisons were interleaved):

- a thread waking from a 1 ms sleep while a planner ran in another thread (the Bezier planner,
  or the GlobalPlanner failing on a crossing layout) got the GIL back 1.6-1.9 ms late at the
  median and more than 2 ms late in 39-47% of wakeups, against 0.1 ms and 1.5-3% with no
  planner;
- the same ``Replanner.step`` (a follow step among 8 discs) took more than 2 ms in 7.6% of 900
  calls beside a planner thread, 4.1% beside a planner process, 2.0% alone;
- the process costs the loop about 0.2 ms of CPU to send a request (pickling the scene: 5 KB
  with 8 obstacles) and 0.1-0.3 ms to receive an outcome with its strip (9.5 KB); the thread
  0.02 ms. Forking takes 3-7 ms (at construction, outside the tick), closing 12 ms.

The thread stays for systems without fork and planners that release the GIL.
"""

from __future__ import annotations

import multiprocessing
import signal
import threading
import warnings
from collections.abc import Mapping
from multiprocessing.connection import Connection

from elastic.control.planning import AnyPlanner, PlanOutcome, PlanRequest, StripFactory, run_plan
from elastic.control.warm import warm_planners
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm

_STOP = None  # the message that ends a worker process
_READY = "ready"  # the worker process's first message: warmed, serving
_READY_TIMEOUT = 120.0  # s a constructor waits for it (kernels compile when the cache is empty)


class ThreadWorker:
    """Plans in a daemon thread (see the module docstring).

    Args:
        planners: ``role -> planner``.
        arm, strip: for the check of :func:`~elastic.control.planning.run_plan` (the strip the
            replanner would build, with its tunables and joint speed limit).
    """

    def __init__(
        self, planners: Mapping[str, AnyPlanner], arm: PlanarArm, strip: StripFactory
    ) -> None:
        self._planners, self._arm, self._strip = planners, arm, strip
        self._cond = threading.Condition()
        self._next: PlanRequest | None = None
        self._last: PlanOutcome | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._serve, name="plan-worker", daemon=True)
        self._thread.start()

    def submit(self, request: PlanRequest) -> None:
        """Queue ``request`` in place of any request not yet started."""
        with self._cond:
            self._next = request
            self._cond.notify_all()

    def outcome(self, request_id: int) -> PlanOutcome | None:
        """The outcome of request ``request_id`` if it is done (never blocks)."""
        last = self._last
        return last if last is not None and last.id == request_id else None

    def wait(self, request_id: int, timeout: float) -> bool:
        """Block up to ``timeout`` s for request ``request_id``'s outcome; True when it is done."""
        with self._cond:
            return self._cond.wait_for(lambda: self.outcome(request_id) is not None, timeout)

    def _serve(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._next is not None or self._closed)
                if self._closed:
                    return
                request, self._next = self._next, None
            assert request is not None
            outcome = run_plan(self._planners[request.role], request, self._arm, self._strip)
            with self._cond:
                self._last = outcome
                self._cond.notify_all()

    @property
    def alive(self) -> bool:
        """The thread is running."""
        return self._thread.is_alive()

    def close(self) -> None:
        """Stop the thread: a plan in progress is finished first, a waiting one dropped."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        if self._thread is not threading.current_thread():
            self._thread.join()


def _serve_process(
    conn: Connection,
    parent_end: Connection,
    planners: Mapping[str, AnyPlanner],
    arm: PlanarArm,
    strip: StripFactory,
) -> None:
    """The worker process: answer the newest request until told to stop or orphaned."""
    parent_end.close()  # else the pipe never reads EOF here when the parent dies (kill -9)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        warm_planners(planners, arm, strip, once=False)
        conn.send(_READY)
        while True:
            request = conn.recv()
            while request is not _STOP and conn.poll():  # only the newest request is served
                request = conn.recv()
            if request is _STOP:
                return
            outcome = run_plan(planners[request.role], request, arm, strip)
            try:
                conn.send(outcome)
            except OSError:
                raise
            except Exception:  # an unpicklable error: send what can be sent
                err = RuntimeError(f"{type(outcome.error).__name__}: {outcome.error}")
                conn.send(
                    PlanOutcome(
                        outcome.id, None, None, outcome.seconds, outcome.finished, error=err
                    )
                )
    except (EOFError, OSError):  # the parent is gone
        return


class ProcessWorker:
    """Plans in one forked process (see the module docstring).

    Args:
        planners: ``role -> planner`` (inherited by the fork: need not be picklable).
        arm, strip: as for :class:`ThreadWorker`.
    """

    def __init__(
        self, planners: Mapping[str, AnyPlanner], arm: PlanarArm, strip: StripFactory
    ) -> None:
        try:
            ctx = multiprocessing.get_context("fork")
        except ValueError as exc:
            raise InputError(
                "fallback_mode 'process' needs fork (a POSIX system); use 'thread'"
            ) from exc
        self._conn, child = ctx.Pipe(duplex=True)
        self._last: PlanOutcome | None = None
        self._closed = False
        self._process = ctx.Process(
            target=_serve_process,
            args=(child, self._conn, planners, arm, strip),
            name="plan-worker",
            daemon=True,
        )
        with warnings.catch_warnings():  # Python >= 3.12 warns on fork beside other threads
            warnings.filterwarnings("ignore", ".* is multi-threaded", DeprecationWarning)
            self._process.start()
        child.close()
        try:
            ready = self._conn.poll(_READY_TIMEOUT) and self._conn.recv() == _READY
        except (EOFError, OSError):  # the process died while it warmed
            ready = False
        if not ready:
            self.close()
            raise RuntimeError("the plan worker process did not start")

    def submit(self, request: PlanRequest) -> None:
        """Send ``request``; the process serves the newest request it has."""
        self._conn.send(request)

    def _drain(self, timeout: float = 0.0) -> None:
        if self._conn.poll(timeout):
            while True:
                self._last = self._conn.recv()
                if not self._conn.poll():
                    break

    def outcome(self, request_id: int) -> PlanOutcome | None:
        """The outcome of request ``request_id`` if it has arrived (never blocks)."""
        self._drain()
        last = self._last
        return last if last is not None and last.id == request_id else None

    def wait(self, request_id: int, timeout: float) -> bool:
        """Block up to ``timeout`` s for request ``request_id``'s outcome; True when it is done."""
        import time

        end = time.perf_counter() + timeout
        while self.outcome(request_id) is None:
            left = end - time.perf_counter()
            if left <= 0:
                return False
            self._drain(left)
        return True

    @property
    def alive(self) -> bool:
        """The process is running."""
        return not self._closed and self._process.is_alive()

    def close(self) -> None:
        """Terminate the process (at once, even mid-plan) and close the pipe."""
        if self._closed:
            return
        self._closed = True
        self._process.terminate()
        self._process.join(1.0)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()
        self._conn.close()
        self._process.close()
