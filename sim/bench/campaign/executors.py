"""Where the campaign's episodes run: the executor seam.

:func:`run_campaign` submits :func:`~sim.bench.campaign.jobs.run_job` for every job to any
:class:`concurrent.futures.Executor` (only ``submit`` and futures are used) and collects the
records in job order; the episode code does not know about the executor. Under latency "none"
or a fixed charge, results are identical for the same seeds whatever the executor, except the
wall-clock keys (every key named ``wall*`` or ``tick_ms*``, see
:func:`~sim.bench.campaign.aggregate.strip_wall`); under "measured" the machine's speed and
load enter every result (:mod:`sim.latency`). :func:`make_executor` builds the executors the
command line offers (:data:`EXECUTORS`): a process pool, in-process serial execution, and a
Dask cluster (:mod:`sim.bench.campaign.dask_executor`).

An executor may say more through attributes (all optional):

- ``window``: how many jobs to keep submitted at once (default: all of them);
- ``lost_worker_errors``: exception types that mean the worker running the job died (the job
  is submitted again, up to ``retries`` times, then recorded as an error: :func:`error_record`);
- ``scheduler_retries``: how often the executor itself already re-runs a job whose worker died
  (counted against ``retries``).
"""

from __future__ import annotations

import os
import queue
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any

from elastic.errors import UnknownOptionError
from sim.bench.campaign.jobs import Job, run_job
from sim.bench.strategies import RELATIVE_COST

EXECUTORS: tuple[str, ...] = ("process", "serial", "dask")
RETRIES = 1
"""Times an episode whose worker died is run again (elsewhere) before it is an error."""

Persist = Callable[[list[tuple[Job, dict[str, Any]]]], None]
"""Called with each batch of finished ``(job, record)`` before they are reported."""


class SerialExecutor(Executor):
    """An :class:`~concurrent.futures.Executor` that runs each call in ``submit`` (for tests and
    debugging: no processes, tracebacks point at the episode)."""

    window = 1  # run_campaign submits the next job only when this one is collected

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # handed to the caller through the future
            fut.set_exception(exc)
        return fut


def make_executor(kind: str, workers: int | None = None, address: str | None = None) -> Executor:
    """``"process"``: a :class:`ProcessPoolExecutor` (``workers`` processes, default the CPU
    count); ``"serial"``: :class:`SerialExecutor`; ``"dask"``:
    :class:`~sim.bench.campaign.dask_executor.DaskExecutor` on ``address`` (``"local[:N]"``,
    default ``"local"`` with ``workers`` workers, or a scheduler's ``tcp://HOST:PORT``).

    Raises:
        UnknownOptionError: ``kind`` is not one of :data:`EXECUTORS`.
        DaskUnavailableError: ``"dask"`` without ``dask.distributed`` installed.
    """
    if kind == "serial":
        return SerialExecutor()
    if kind == "process":
        return ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1)
    if kind == "dask":
        from sim.bench.campaign.dask_executor import DaskExecutor

        return DaskExecutor(address or "local", workers=workers)
    raise UnknownOptionError("executor", kind, EXECUTORS)


def error_record(job: Job, error: BaseException, attempts: int) -> dict[str, Any]:
    """The record of an episode that has no result: which episode, the error, the attempts."""
    return {
        **job.fields(),
        "error": f"{type(error).__name__}: {error}",
        "attempts": attempts,
    }


def _longest_first(jobs: Sequence[Job]) -> list[Job]:
    """``jobs`` in the order to pop them from the end: the longest (by RELATIVE_COST) first."""
    order = sorted(
        jobs, key=lambda j: (-RELATIVE_COST.get(j.strategy, 1.0) * j.config.n_obstacles, j.index)
    )
    return order[::-1]


def _drain(finished: queue.SimpleQueue[Future]) -> list[Future]:
    """The futures done so far: waits for the first (Ctrl-C interrupts the wait)."""
    batch = [finished.get()]
    while True:
        try:
            batch.append(finished.get_nowait())
        except queue.Empty:
            return batch


def run_campaign(
    jobs: Sequence[Job],
    executor: Executor,
    progress: Callable[[dict[str, Any]], None] | None = None,
    *,
    persist: Persist | None = None,
    on_retry: Callable[[Job, BaseException], None] | None = None,
    retries: int = RETRIES,
    run: Callable[[Job], dict[str, Any]] = run_job,
) -> list[dict[str, Any]]:
    """Run ``run(job)`` for ``jobs`` on ``executor`` (longest first); the records in job order.

    Each batch of finished records goes to ``persist`` (e.g. the store), then each record to
    ``progress``. A job whose worker died (``executor.lost_worker_errors``) is submitted again
    (``on_retry`` is told) until it has had ``retries`` retries, then gets an
    :func:`error_record`. Any other error (or Ctrl-C) cancels the jobs not yet finished and is
    raised, after the records finished with it have been persisted.
    """
    lost: tuple[type[BaseException], ...] = tuple(getattr(executor, "lost_worker_errors", ()))
    scheduler_retries = int(getattr(executor, "scheduler_retries", 0))
    ours = max(0, retries - scheduler_retries)  # the scheduler's own retries count as ours
    pending = _longest_first(jobs)
    window = getattr(executor, "window", None) or max(1, len(pending))
    running: dict[Future, tuple[Job, int]] = {}  # -> (job, retries so far)
    finished: queue.SimpleQueue[Future] = queue.SimpleQueue()  # O(1) per episode, any size
    records: dict[int, dict[str, Any]] = {}

    def submit(job: Job, tries: int) -> None:
        fut = executor.submit(run, job)
        running[fut] = (job, tries)
        fut.add_done_callback(finished.put)

    try:
        while pending or running:
            while pending and len(running) < window:
                submit(pending.pop(), 0)
            batch, failure = [], None
            for fut in _drain(finished):
                job, tries = running.pop(fut)
                exc = fut.exception()
                if exc is None:
                    batch.append((job, fut.result()))
                elif not isinstance(exc, lost):
                    failure = failure or exc
                elif tries < ours:
                    if on_retry is not None:
                        on_retry(job, exc)
                    submit(job, tries + 1)
                else:
                    attempts = (tries + 1) * (1 + scheduler_retries)
                    batch.append((job, error_record(job, exc, attempts)))
            if persist is not None:
                persist(batch)
            for job, rec in batch:
                records[job.index] = rec
                if progress is not None:
                    progress(rec)
            if failure is not None:
                raise failure
    except BaseException:
        for fut in running:  # do not run the rest of the campaign before reporting the error
            fut.cancel()
        raise
    return [records[j.index] for j in jobs]
