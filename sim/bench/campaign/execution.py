"""How ``python -m sim.bench`` runs its episodes: where (``--executor``, ``--dask``), persisted
and resumable (``--out-dir D``, ``--resume``), with a progress bar.

:func:`execute` keys every job (:func:`~sim.bench.campaign.fingerprint.episode_key`), opens the
store ``D/bench-campaign.jsonl`` (:mod:`sim.bench.campaign.store`), runs the jobs it does not
hold a finished result for on the chosen executor (each finished batch appended and fsync'ed
before it is counted), and returns every job's record read back from the store, so the report
is the same whether the campaign ran at once or in several resumed parts.

Exit status (raised as ``SystemExit``): 2 with one line on stderr for bad usage (a bad
``--dask``, no ``dask.distributed``, a store of another campaign or in use, a worker with other
code, an unreachable scheduler); 130 after Ctrl-C, when the finished episodes are kept and
``--resume`` continues.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from typing import Any, NoReturn

from elastic.errors import ElasticError
from sim.bench.campaign.executors import make_executor, run_campaign
from sim.bench.campaign.fingerprint import campaign_identity, episode_key
from sim.bench.campaign.jobs import Job
from sim.bench.campaign.progress import CampaignProgress
from sim.bench.campaign.store import STORE_NAME, EpisodeStore
from sim.cli import EXIT_INTERRUPTED


def add_execution_arguments(p: argparse.ArgumentParser) -> None:
    """``--dask ADDRESS`` and ``--resume`` (``--executor``, ``--workers`` and ``--out-dir`` are
    the campaign parser's)."""
    p.add_argument(
        "--dask",
        metavar="ADDRESS",
        default=None,
        help="run on Dask instead of --executor: local[:N] starts a local cluster of N worker "
        "processes (default --workers, else the CPU count), tcp://HOST:PORT connects to a "
        f"running scheduler (needs the cluster extra: {_hint()})",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help=f"continue the campaign whose results are in <out-dir>/{STORE_NAME}: skip the "
        "episodes it finished (refused if its arguments or code differ)",
    )


def _hint() -> str:
    from sim.bench.campaign.dask_executor import INSTALL_HINT

    return INSTALL_HINT


def _fail(prog: str, message: str) -> NoReturn:
    print(f"{prog}: error: {message}", file=sys.stderr)
    raise SystemExit(2)


HOLD_ENV = "SIM_BENCH_HOLD_AFTER"
"""A test seam: with this environment variable set to N, the campaign holds still (sleeps,
interruptible) once N episodes are stored, so that a test's Ctrl-C or kill lands mid-campaign
however fast the episodes run and however starved the test is (tests/test_campaign_execution.py).
Unset in normal use."""


def _hold_after(finished: int) -> None:
    """Block, interruptibly, once ``finished`` reaches :data:`HOLD_ENV` (when it is set)."""
    hold = os.environ.get(HOLD_ENV)
    if hold is not None and finished >= int(hold):
        while True:
            time.sleep(0.05)


def _executor(args: argparse.Namespace, meta: dict[str, Any], prog: str) -> Executor:
    """The executor the arguments ask for; ``meta``'s execution keys updated for Dask."""
    address = args.dask or ("local" if args.executor == "dask" else None)
    if address is None:
        return make_executor(args.executor, meta["workers"])
    try:
        ex = make_executor("dask", args.workers, address=address)
    except (ElasticError, ImportError) as exc:
        _fail(prog, str(exc))
    meta.update(executor="dask", dask=address, workers=getattr(ex, "workers", None))
    return ex


def execute(
    args: argparse.Namespace, jobs: Sequence[Job], meta: dict[str, Any], prog: str
) -> list[dict[str, Any]]:
    """Run the campaign ``jobs`` as ``args`` say; every job's record in job order (finished,
    or an error record). ``meta`` is the campaign's (its identity without the execution keys).

    Raises:
        SystemExit: 2 for bad usage, 130 after Ctrl-C (see the module docstring).
    """
    keys = {j.index: episode_key(j) for j in jobs}
    identity = campaign_identity(meta, [keys[j.index] for j in jobs])
    try:
        store = EpisodeStore.open(args.out_dir / STORE_NAME, identity, resume=args.resume)
    except ElasticError as exc:
        _fail(prog, str(exc))
    with store:
        todo = [j for j in jobs if keys[j.index] not in store.finished]
        if store.torn:
            print(f"{store.path}: torn last line cut off, its episode runs again", file=sys.stderr)
        if todo:
            _run(args, jobs, todo, meta, store, keys, prog)
        else:
            print(f"sim.bench: all {len(jobs)} episodes are in {store.path}", file=sys.stderr)
        records = store.records([keys[j.index] for j in jobs])
    errors = sum(1 for r in records if "error" in r)
    if errors:
        print(
            f"{errors} episode(s) recorded as errors, their worker died on every attempt "
            f"(in {store.path}; --resume runs them again)",
            file=sys.stderr,
        )
    return [r | {"index": j.index} for j, r in zip(jobs, records, strict=True)]


def _run(
    args: argparse.Namespace,
    jobs: Sequence[Job],
    todo: Sequence[Job],
    meta: dict[str, Any],
    store: EpisodeStore,
    keys: dict[int, str],
    prog: str,
) -> None:
    """Run ``todo`` on the executor ``args`` ask for, each finished batch appended to
    ``store`` before the progress bar counts it."""

    def persist(batch: list[tuple[Job, dict[str, Any]]]) -> None:
        store.append((keys[job.index], rec) for job, rec in batch)
        _hold_after(len(store.finished))

    try:
        with _executor(args, meta, prog) as ex:
            _banner(jobs, todo, meta, store, args.resume)
            dashboard = getattr(ex, "dashboard", None)
            bar = CampaignProgress(len(jobs), done=len(jobs) - len(todo), dashboard=dashboard)
            run_campaign(todo, ex, bar, persist=persist, on_retry=bar.retried)
    except KeyboardInterrupt:
        print(
            f"\n{prog}: interrupted, no report written; {len(store.finished)} of {len(jobs)} "
            f"episodes are in {store.path}, the same command with --resume continues",
            file=sys.stderr,
        )
        raise SystemExit(EXIT_INTERRUPTED) from None
    except ElasticError as exc:  # e.g. a worker with other code
        _fail(prog, str(exc))


def _banner(
    jobs: Sequence[Job],
    todo: Sequence[Job],
    meta: dict[str, Any],
    store: EpisodeStore,
    resume: bool,
) -> None:
    n_strategies = len(meta["strategies"])
    where = meta["executor"] + (f" {meta['dask']}" if meta.get("dask") else "")
    resumed = f"; {len(jobs) - len(todo)} already in {store.path}" if resume else ""
    print(
        f"sim.bench: {len(jobs)} episodes ({n_strategies} strategies x "
        f"{len({j.config for j in jobs})} configs), {where} executor, {meta['workers']} worker(s)"
        f"{resumed}; results appended to {store.path}",
        file=sys.stderr,
    )
