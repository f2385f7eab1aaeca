"""Where the campaign's episodes run: the executor seam.

:func:`run_campaign` submits :func:`~sim.bench.campaign.jobs.run_job` for every job to any
:class:`concurrent.futures.Executor` (only ``submit`` and futures are used) and collects the
records in job order; the episode code does not know about the executor. Under latency "none"
or a fixed charge, results are identical for the same seeds whatever the executor, except the
wall-clock keys (every key named ``wall*`` or ``tick_ms*``, see
:func:`~sim.bench.campaign.aggregate.strip_wall`); under "measured" the machine's speed and
load enter every result (:mod:`sim.latency`). :func:`make_executor`
builds the executors the command line offers (:data:`EXECUTORS`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from typing import Any

from elastic.errors import UnknownOptionError
from sim.bench.campaign.jobs import Job, run_job
from sim.bench.strategies import RELATIVE_COST

EXECUTORS: tuple[str, ...] = ("process", "serial")


class SerialExecutor(Executor):
    """An :class:`~concurrent.futures.Executor` that runs each call in ``submit`` (for tests and
    debugging: no processes, tracebacks point at the episode)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # handed to the caller through the future
            fut.set_exception(exc)
        return fut


def make_executor(kind: str, workers: int | None = None) -> Executor:
    """``"process"``: a :class:`ProcessPoolExecutor` (``workers`` processes, default the CPU
    count); ``"serial"``: :class:`SerialExecutor`.

    Raises:
        UnknownOptionError: ``kind`` is not one of :data:`EXECUTORS`.
    """
    if kind == "serial":
        return SerialExecutor()
    if kind == "process":
        return ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1)
    raise UnknownOptionError("executor", kind, EXECUTORS)


def run_campaign(
    jobs: Sequence[Job],
    executor: Executor,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run ``jobs`` on ``executor`` (longest first); the records in job order.

    ``progress`` is called with each record as it finishes. On an error (or Ctrl-C) the jobs not
    yet started are cancelled and the error is raised.
    """
    order = sorted(
        jobs, key=lambda j: (-RELATIVE_COST.get(j.strategy, 1.0) * j.config.n_obstacles, j.index)
    )
    futures = [executor.submit(run_job, job) for job in order]
    records: dict[int, dict[str, Any]] = {}
    try:
        for fut in as_completed(futures):
            rec = fut.result()
            records[rec["index"]] = rec
            if progress is not None:
                progress(rec)
    except BaseException:
        for fut in futures:  # do not run the rest of the campaign before reporting the error
            fut.cancel()
        raise
    return [records[j.index] for j in jobs]
