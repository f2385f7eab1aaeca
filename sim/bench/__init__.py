"""sim.bench: every benchmark of the project, above the library (``elastic`` measures nothing).

Programs (each prints its tables and writes a report, Markdown, JSON and plots, under ``logs/``):

- ``python -m sim.bench``: the campaign, seeded episodes of the demo's loop for every strategy
  (:mod:`sim.bench.campaign`, the strategies in :mod:`sim.bench.strategies`);
- ``python -m sim.bench.paper``: the paper's Tables 1a-2b re-run beside its numbers
  (:mod:`sim.bench.paper`);
- ``python -m sim.bench.success``: the planners' success rates on random scenes
  (:mod:`sim.bench.success`);
- ``python -m sim.bench.ompl``: OMPL's validity checks and planners beside Bezier
  (:mod:`sim.bench.ompl`);
- ``python -m sim.bench.tick``: the strip's and the replanner's tick cost
  (:mod:`sim.bench.tick`);
- ``python -m sim.bench.scaling``: the campaign on a Dask local cluster against the process
  pool, 1 and 2 workers (:mod:`sim.bench.scaling`);
- ``python -m sim.bench.bezier_n``, ``python -m sim.bench.global_n``: the planners for 3 and 5
  links beside OMPL.

``python -m sim.bench.docs`` writes docs/BENCHMARKS.md from their reports (:mod:`sim.bench.docs`).

They share :mod:`sim.bench.report` (tables, provenance, files, plots) and :mod:`sim.bench.cli`.
"""

from sim.bench.campaign import (
    EXECUTORS,
    Job,
    SerialExecutor,
    make_executor,
    run_campaign,
    run_job,
)
from sim.bench.strategies import STRATEGIES, available, make_factory

__all__ = [
    "EXECUTORS",
    "STRATEGIES",
    "Job",
    "SerialExecutor",
    "available",
    "make_executor",
    "make_factory",
    "run_campaign",
    "run_job",
]
