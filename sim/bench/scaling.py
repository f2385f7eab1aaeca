"""``python -m sim.bench.scaling``: what running the campaign on Dask costs, and how it scales.

A small fixed campaign (by default 32 episodes: ``elastic`` and ``open-loop``, modes moving and
crossing, 2 and 4 obstacles, 1 and 2 units/s, 2 seeds, 10 s each) runs on the process pool and
on a Dask local cluster (:mod:`sim.bench.campaign.dask_executor`), each with 1 and 2 workers,
``--repeats`` times in rotating order (so a change of the machine's load hits every executor),
through the campaign's real path: :func:`~sim.bench.campaign.executors.run_campaign` appending
to a JSON-lines store (:mod:`sim.bench.campaign.store`).

Per run it measures the executor's start, the campaign itself and the stop. The start ends
when every worker is ready in the same state on both executors (:func:`ready_executor`: the
process started, the episode code imported, the compiled kernels loaded, :func:`warm_worker`),
so the campaign's time is the episodes' alone; ``total`` is the three together. The ratios are
medians over the repeats of ratios within one repeat: Dask's overhead per episode is
``campaign(dask, k) / campaign(process pool, k) - 1`` (target: at most 5%), the speed-up
``campaign(1 worker) / campaign(2 workers)``. Beside the wall-clock time it sums the CPU time
each worker process spent during its episodes (every thread: a Dask worker's event loop too,
:func:`cpu_timed_job`), which a loaded machine distorts less. The episodes run under latency
"none" (:class:`~sim.episode.EpisodeConfig`'s default), so every run's records must be
identical, wall-clock keys aside. Writes ``<out-dir>/bench-scaling.md`` and ``.json``; exit
status 0 after a run, 2 for bad usage (or without ``dask.distributed``: ``pip install -e
".[cluster]"``).

Example::

    python -m sim.bench.scaling --repeats 5
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

from sim.bench.campaign import Job, episode_configs, make_executor, run_campaign, strip_wall
from sim.bench.campaign.dask_executor import INSTALL_HINT
from sim.bench.campaign.fingerprint import episode_key
from sim.bench.campaign.jobs import run_job
from sim.bench.campaign.store import EpisodeStore
from sim.bench.cli import command_line, csv_type, publish
from sim.bench.report import (
    format_markdown,
    machine_info,
    machine_line,
    verdict,
)
from sim.bench.strategies import STRATEGIES
from sim.episode import EpisodeConfig

PROG = "python -m sim.bench.scaling"
OVERHEAD_TARGET = 0.05  # Dask's extra time per episode over the process pool's, at most
KINDS: tuple[str, ...] = ("process", "dask")
TIMES: tuple[str, ...] = ("start", "campaign", "stop", "total", "cpu")  # s, per run
CPU_KEY = "worker_cpu_seconds"


def fixed_jobs(strategies: Sequence[str], episodes: int, duration: float) -> list[Job]:
    """The fixed campaign: ``strategies`` x moving, crossing x 2, 4 obstacles x 1, 2 units/s x
    ``episodes`` seeds, ``duration`` simulated s each (2 legs)."""
    base = EpisodeConfig(duration=float(duration), legs=2)
    configs = episode_configs(("moving", "crossing"), (2, 4), (1.0, 2.0), episodes, 0, base)
    pairs = [(s, c) for s in strategies for c in configs]
    return [Job(i, s, replace(c, strategy=s)) for i, (s, c) in enumerate(pairs)]


def warm_worker() -> None:
    """Import the episode code and load the compiled kernels (once in each worker process)."""
    import sim.bench.campaign.jobs  # noqa: F401
    from elastic.jit import warm_up

    warm_up()


def _pid_after_a_while(_: int) -> int:
    time.sleep(0.05)  # so that one worker does not take every call
    return os.getpid()


def ready_executor(kind: str, workers: int) -> Executor:
    """A process pool or a Dask local cluster of ``workers`` workers, each of which has run
    :func:`warm_worker`: a process pool starts its processes on the first call and runs its
    initializer there before any call, so this waits until ``workers`` processes answered."""
    if kind == "dask":
        ex = make_executor("dask", workers, address=f"local:{workers}")
        ex.client.run(warm_worker)  # type: ignore[attr-defined]
        return ex
    pool = ProcessPoolExecutor(max_workers=workers, initializer=warm_worker)
    pids: set[int] = set()
    while len(pids) < workers:
        pids.update(pool.map(_pid_after_a_while, range(workers)))
    return pool


def cpu_timed_job(job: Job) -> dict[str, Any]:
    """:func:`~sim.bench.campaign.jobs.run_job`, plus the CPU time (s) its worker process spent
    meanwhile, every thread counted (a Dask worker's event loop too): :data:`CPU_KEY`."""
    c0 = time.process_time()
    record = run_job(job)
    return record | {CPU_KEY: time.process_time() - c0}


def timed_run(kind: str, workers: int, jobs: Sequence[Job]) -> dict[str, Any]:
    """One campaign of ``jobs`` on ``kind`` with ``workers``: start, campaign and stop times
    (s), the workers' CPU time over the episodes (s, ``cpu``) and the records (through a store
    in a temporary directory, as the campaign runs)."""
    t0 = time.perf_counter()
    ex = ready_executor(kind, workers)
    t1 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        store = EpisodeStore.open(Path(tmp) / "episodes.jsonl", {"scaling": kind}, resume=False)
        with store:

            def persist(batch: list[tuple[Job, dict[str, Any]]]) -> None:
                store.append((episode_key(j), r) for j, r in batch)

            records = run_campaign(jobs, ex, persist=persist, run=cpu_timed_job)
            t2 = time.perf_counter()
    ex.shutdown()
    t3 = time.perf_counter()
    times = {"start": t1 - t0, "campaign": t2 - t1, "stop": t3 - t2, "total": t3 - t0}
    cpu = sum(r.pop(CPU_KEY) for r in records)
    return times | {"cpu": cpu, "records": records}


def measure(jobs: Sequence[Job], repeats: int, workers: Sequence[int]) -> dict[str, Any]:
    """Every (kind, workers) ``repeats`` times, the order rotated each repeat."""
    cells = [(k, w) for w in workers for k in KINDS]
    runs: dict[str, list[dict[str, Any]]] = {f"{k}:{w}": [] for k, w in cells}
    reference = None
    identical = True
    for r in range(repeats):
        for k, w in cells[r % len(cells) :] + cells[: r % len(cells)]:
            run = timed_run(k, w, jobs)
            records = strip_wall(run.pop("records"))
            reference = records if reference is None else reference
            identical = identical and records == reference
            run["load_1min"] = os.getloadavg()[0]
            runs[f"{k}:{w}"].append(run)
            print(
                f"repeat {r + 1}/{repeats} {k}:{w}: start {run['start']:.2f} s, campaign "
                f"{run['campaign']:.2f} s, load {run['load_1min']:.2f}",
                file=sys.stderr,
            )
    return {"runs": runs, "identical": identical}


def _paired(runs: dict[str, list[dict]], a: str, b: str, key: str = "campaign") -> float:
    """Median over repeats of ``key(a) / key(b)`` within each repeat."""
    return statistics.median(x[key] / y[key] for x, y in zip(runs[a], runs[b], strict=True))


def summarise(res: dict[str, Any], n_jobs: int, workers: Sequence[int]) -> dict[str, Any]:
    """Medians per cell, Dask's overhead per episode, the 1 -> 2 worker speed-ups, the target."""
    runs = res["runs"]
    cells = {
        name: {key: statistics.median(x[key] for x in rs) for key in TIMES}
        | {
            "ms_per_episode": 1e3 * statistics.median(x["campaign"] for x in rs) / n_jobs,
            "cpu_ms_per_episode": 1e3 * statistics.median(x["cpu"] for x in rs) / n_jobs,
        }
        for name, rs in runs.items()
    }
    overhead = {w: _paired(runs, f"dask:{w}", f"process:{w}") - 1 for w in workers}
    cpu_overhead = {w: _paired(runs, f"dask:{w}", f"process:{w}", "cpu") - 1 for w in workers}
    speedup = (
        {k: _paired(runs, f"{k}:{workers[0]}", f"{k}:{workers[-1]}") for k in KINDS}
        if len(workers) > 1
        else {}
    )
    worst = max(overhead.values())
    target = {
        "name": f"Dask local cluster's overhead per episode <= {OVERHEAD_TARGET:.0%} of the "
        "process pool's",
        "holds": worst <= OVERHEAD_TARGET,
        "detail": ", ".join(f"{w} worker(s) {100 * o:+.1f}%" for w, o in overhead.items()),
    }
    return {
        "cells": cells,
        "overhead": overhead,
        "cpu_overhead": cpu_overhead,
        "speedup": speedup,
        "target": target,
    }


def report(doc: dict[str, Any]) -> str:
    """The Markdown report (also printed)."""
    s = doc["summary"]
    head = ["executor", "workers", "start s", "campaign s", "ms per episode", "worker CPU ms "
            "per episode", "stop s", "total s"]  # fmt: skip
    rows = []
    for name, c in s["cells"].items():
        kind, w = name.split(":")
        label = "Dask LocalCluster" if kind == "dask" else "process pool"
        times = [f"{c['start']:.2f}", f"{c['campaign']:.2f}", f"{c['ms_per_episode']:.0f}"]
        times.append(f"{c['cpu_ms_per_episode']:.0f}")
        rows.append([label, w, *times, f"{c['stop']:.2f}", f"{c['total']:.2f}"])
    loads = [x["load_1min"] for rs in doc["runs"].values() for x in rs]
    lines = [
        f"# Campaign scaling (`{doc['command']}`)",
        "",
        f"{doc['episodes']} episodes ({', '.join(doc['strategies'])}; moving and crossing, 2 and "
        f"4 obstacles, 1 and 2 units/s, {doc['seeds']} seeds, {doc['duration']:g} s each), "
        f"{doc['repeats']} repeats in rotating order, latency none; medians. Start: until every "
        "worker has imported the episode code and loaded the compiled kernels.",
        "",
        format_markdown(head, rows),
        "",
        "Paired ratios (medians over repeats of the ratio within a repeat): "
        + "; ".join(
            f"Dask / process pool at {w} worker(s) {1 + o:.3f}" for w, o in s["overhead"].items()
        )
        + "".join(f"; {k} 1 -> 2 workers speed-up {v:.2f}x" for k, v in s["speedup"].items())
        + ". Worker CPU time per episode, Dask / process pool: "
        + "; ".join(f"{1 + o:.3f} at {w} worker(s)" for w, o in s["cpu_overhead"].items())
        + " (on a loaded machine the CPU time says more than the wall-clock time).",
        "",
        "- " + verdict(s["target"]["holds"], s["target"]["name"], s["target"]["detail"]),
        f"- records identical on every executor, wall-clock keys aside: "
        f"{'yes' if doc['identical'] else 'NO'}",
        "",
        f"Load (1 min) during the runs: {min(loads):.2f} to {max(loads):.2f} on "
        f"{os.cpu_count()} cores.",
        "",
        machine_line(doc["machine"]),
    ]
    return "\n".join(lines) + "\n"


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows every default)."""
    p = argparse.ArgumentParser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=5, help="runs of each executor (default 5)")
    p.add_argument("--episodes", type=int, default=2, help="seeds per cell (default 2)")
    p.add_argument(
        "--duration", type=float, default=10.0, help="simulated s per episode (default 10)"
    )
    p.add_argument(
        "--strategies",
        type=csv_type(str),
        default=("elastic", "open-loop"),
        help="comma-separated (default elastic,open-loop)",
    )
    p.add_argument(
        "--workers", type=csv_type(int), default=(1, 2), help="worker counts (default 1,2)"
    )
    p.add_argument("--out-dir", type=Path, default=Path("logs"), help="report directory (logs)")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point: 0 after a run, 2 for bad usage."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.episodes < 1 or min(args.workers) < 1 or args.duration <= 0:
        parser.error("--repeats, --episodes and --workers must be >= 1, --duration > 0")
    unknown = [s for s in args.strategies if s not in STRATEGIES]
    if unknown:
        parser.error(f"unknown strategies {','.join(unknown)}; valid: {','.join(STRATEGIES)}")
    if importlib.util.find_spec("distributed") is None:
        parser.error(f"needs dask.distributed: {INSTALL_HINT}")
    jobs = fixed_jobs(args.strategies, args.episodes, args.duration)
    machine = machine_info()
    res = measure(jobs, args.repeats, sorted(args.workers))
    doc = {
        "command": command_line(PROG, argv),
        "episodes": len(jobs),
        "strategies": list(args.strategies),
        "seeds": args.episodes,
        "duration": args.duration,
        "repeats": args.repeats,
        **res,
        "summary": summarise(res, len(jobs), sorted(args.workers)),
        "machine": machine,
    }
    publish(args.out_dir, "bench-scaling", report(doc), doc)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
