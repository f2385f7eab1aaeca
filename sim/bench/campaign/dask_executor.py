"""The campaign on a Dask cluster: a :class:`concurrent.futures.Executor` over ``distributed``.

:class:`DaskExecutor` is Dask's own ``concurrent.futures`` executor (``Client.get_executor``,
``pure=False`` so a job submitted again is a new task) on either

- ``"local"`` / ``"local:N"``: a :class:`distributed.LocalCluster` it starts and stops, ``N``
  worker processes (default: the CPU count) of one thread each, scheduler and dashboard on
  127.0.0.1; its scheduler re-runs nothing itself (``allowed_failures=0``), so the campaign's
  one retry of an episode whose worker died (:func:`~sim.bench.campaign.executors.run_campaign`)
  is the only one; its workers are not daemonic processes (``distributed.worker.daemon``, set
  while the executor lives), so an episode may start a process (the asynchronous planner);
- ``"tcp://HOST:PORT"``: a running scheduler (``dask scheduler``, with ``dask worker
  tcp://HOST:PORT`` on each machine), which it only connects to. Such a scheduler re-runs a
  task whose worker died ``distributed.scheduler.allowed-failures`` times (default 3): those
  count as the campaign's retries (``scheduler_retries``).

Every task checks, in its worker, that the worker computes with the same code as this process
(:func:`~sim.bench.campaign.fingerprint.code_version`), and raises :class:`CodeMismatchError`
otherwise, and that the worker is not a daemonic process (:class:`DaemonicWorkerError`: Dask's
default, under which an episode could not start its planner process); the workers present at
the start are checked (and their imports warmed) at once.
``distributed`` is imported only here, and only when an executor is made
(:class:`DaskUnavailableError` without the ``cluster`` extra).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any

from elastic.errors import ElasticError, InputError
from sim.bench.campaign.fingerprint import code_version

INSTALL_HINT = 'pip install -e ".[cluster]"'
CONNECT_TIMEOUT = 10.0  # s to reach a remote scheduler
QUIET_WORKER: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}
"""Dask settings of a local cluster's workers, which run one CPU-bound episode at a time: their
event loop takes the GIL from the episode's thread at every wake-up, and on a loaded machine
the episode then waits to be scheduled again. So no statistical profiler (every 10 ms), and the
event-loop tick, the memory and the system monitors every 1, 1 and 2 s instead of 20, 100 and
500 ms (heartbeats are unchanged). With them, and without Dask's pre-spawn
``MALLOC_TRIM_THRESHOLD_=65536`` (:func:`_local_cluster`), a worker spends the process pool's
CPU time per episode."""


class DaskUnavailableError(ElasticError, ImportError):
    """``dask.distributed`` is not installed (the ``cluster`` extra)."""


class CodeMismatchError(ElasticError):
    """A worker computes with other code than the campaign (another project version)."""


class DaemonicWorkerError(ElasticError):
    """A worker is a daemonic process, which may not start one: the elastic controller plans in
    a process of its own under measured latency."""


SWITCH_INTERVAL = 0.05
"""s, the Python thread switch interval of a local cluster's workers (default 0.005): how long
the episode's thread may keep the GIL when the worker's event loop asks for it. Measured with
``python -m sim.bench.scaling --repeats 3 --episodes 1`` on the quiet machine: the local
cluster's overhead per episode over the process pool +2.4 to +6.3 % in three runs with it, +5.6
to +12.1 % in two runs without."""
NON_DAEMON_HINT = "start `dask worker` with DASK_DISTRIBUTED__WORKER__DAEMON=False"


def parse_address(address: str, workers: int | None = None) -> tuple[str, int | None]:
    """``("local", N)`` for ``"local"`` / ``"local:N"`` (``N`` default ``workers``, else the
    CPU count), ``(address, None)`` for a scheduler address ``"tcp://HOST:PORT"``.

    Raises:
        InputError: anything else, ``N < 1``, or ``local:N`` together with another ``workers``.
    """
    if address == "local" or address.startswith("local:"):
        n_text = address.partition(":")[2]
        try:
            n = int(n_text) if n_text else (workers or os.cpu_count() or 1)
        except ValueError:
            n = 0
        if n < 1:
            raise InputError(f"--dask {address}: N of local:N must be an integer >= 1")
        if n_text and workers is not None and workers != n:
            raise InputError(f"--dask {address} and --workers {workers} disagree: give one")
        return "local", n
    if "://" in address and address.split("://", 1)[1]:
        return address, None
    raise InputError(
        f"--dask takes local, local:N or a scheduler's tcp://HOST:PORT, not {address!r}"
    )


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:
        raise DaskUnavailableError(
            f"--dask needs dask.distributed ({exc.name or exc}): {INSTALL_HINT}"
        ) from None
    return distributed


def worker_code_version() -> str:
    """This process's :func:`code_version`, after importing the episode code (run on workers).

    Raises:
        DaemonicWorkerError: this process is daemonic.
    """
    import sim.bench.campaign.jobs  # noqa: F401  (warm the imports the episodes need)

    _check_not_daemonic()
    return code_version()


def run_checked(expected: str, fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` in a worker whose code version is ``expected``, not a daemonic process.

    Raises:
        CodeMismatchError: the worker runs other code.
        DaemonicWorkerError: the worker is a daemonic process.
    """
    found = code_version()
    if found != expected:
        raise CodeMismatchError(_mismatch(_worker_name(), found, expected))
    _check_not_daemonic()
    return fn(*args)


def _check_not_daemonic() -> None:
    import multiprocessing

    if multiprocessing.current_process().daemon:
        raise DaemonicWorkerError(
            f"worker {_worker_name()} is a daemonic process, which cannot start the elastic "
            f"controller's planner process: {NON_DAEMON_HINT}"
        )


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


def _mismatch(worker: str, found: str, expected: str) -> str:
    return (
        f"worker {worker} runs other code (version {found[:12]}, the campaign's "
        f"{expected[:12]}): install the same version of elastic-strips (and numpy, scipy, "
        "pymunk, ompl) on every worker"
    )


class DaskExecutor(Executor):
    """Episodes on a Dask cluster (see the module docstring). A context manager: leaving it
    cancels what is left, closes the client and stops a local cluster.

    Attributes:
        address: ``"local"`` or the scheduler's address.
        client: the :class:`distributed.Client`.
        dashboard: the dashboard's URL, None when there is none (a local cluster without
            bokeh).
        workers: worker threads at the start.
        lost_worker_errors: ``(KilledWorker,)``: the error of a task whose worker died.
        scheduler_retries: the scheduler's own retries of such a task.

    Raises:
        DaskUnavailableError: ``distributed`` is not installed.
        InputError: a bad address, or a scheduler that cannot be reached.
        CodeMismatchError: a worker runs other code.
        DaemonicWorkerError: a worker is a daemonic process.
    """

    def __init__(self, address: str = "local", workers: int | None = None) -> None:
        distributed = _import_distributed()
        from distributed.scheduler import KilledWorker

        kind, n = parse_address(address, workers)
        self.address = kind
        self.lost_worker_errors: tuple[type[BaseException], ...] = (KilledWorker,)
        self._cluster = None
        self._non_daemon: Any = None
        if kind == "local":
            import dask.config

            # Read by the nannies at every worker (re)start: workers may then start processes
            # (the elastic controller plans in one under measured latency).
            self._non_daemon = dask.config.set({"distributed.worker.daemon": False})
            self._cluster = _local_cluster(distributed, int(n or 1))
            self.client = distributed.Client(self._cluster, set_as_default=False)
        else:
            try:
                self.client = distributed.Client(
                    kind, timeout=CONNECT_TIMEOUT, set_as_default=False
                )
            except (OSError, TimeoutError) as exc:
                raise InputError(f"--dask {kind}: cannot reach the scheduler ({exc})") from None
        try:
            self._start()
        except BaseException:
            self.shutdown()
            raise

    def _start(self) -> None:
        self.scheduler_retries = int(
            self.client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.allowed_failures)
        )
        self.code = code_version()
        for worker, found in self.client.run(worker_code_version).items():
            if found != self.code:
                raise CodeMismatchError(_mismatch(worker, found, self.code))
        if self._cluster is not None:  # its workers share our terminal: Ctrl-C is ours
            self.client.register_plugin(_ignore_sigint_plugin())
        self.workers = sum(self.client.nthreads().values())
        self.dashboard: str | None = self.client.dashboard_link
        if self._cluster is not None and not _has_bokeh():
            self.dashboard = None  # the page would only say to install bokeh
        self._inner = self.client.get_executor(pure=False)

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        if kwargs:
            raise TypeError("DaskExecutor.submit takes positional arguments only")
        return self._inner.submit(run_checked, self.code, fn, *args)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Cancel the tasks not yet finished (run_campaign collects every result it returns),
        close the client, stop a local cluster."""
        inner = getattr(self, "_inner", None)
        if inner is not None:
            inner.shutdown(wait=False)
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()
        if self._non_daemon is not None:
            self._non_daemon.__exit__(None, None, None)
            self._non_daemon = None


def _local_cluster(distributed: Any, n: int) -> Any:
    """A LocalCluster of ``n`` single-threaded worker processes on 127.0.0.1 whose scheduler
    re-runs nothing itself, with :data:`QUIET_WORKER` and without Dask's pre-spawn
    ``MALLOC_TRIM_THRESHOLD_``: glibc then trims the heap on nearly every free, which cost the
    same episodes 10 to 14% more CPU time here, on the process pool as on Dask. The nannies read
    these settings when they are made, and keep them when they restart a worker."""
    import dask.config

    environ = dask.config.get("distributed.nanny.pre-spawn-environ")
    environ = {k: v for k, v in environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}
    with dask.config.set(QUIET_WORKER | {"distributed.nanny.pre-spawn-environ": environ}):
        return distributed.LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:8787",
            scheduler_kwargs={"allowed_failures": 0},
        )


def _ignore_sigint_plugin() -> Any:
    """A worker plugin that makes a local cluster's workers ignore SIGINT: Ctrl-C in the
    terminal reaches every process of the group, and the campaign, not each worker, handles it
    (it cancels the tasks and stops the cluster). It also sets their thread switch interval
    (:data:`SWITCH_INTERVAL`)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class IgnoreSigint(WorkerPlugin):
        name = "elastic-strips-ignore-sigint"

        def setup(self, worker: Any) -> None:
            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)
            sys.setswitchinterval(SWITCH_INTERVAL)

    return IgnoreSigint()


def _has_bokeh() -> bool:
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None
