"""``python -m sim.bench.startup``: how soon the arm moves after a controller is built.

:mod:`sim.bench.startup.probe` runs one fresh process (the demo's first leg under measured
latency) and reports its start-up; :mod:`sim.bench.startup.measure` runs it with the kernel
cache as it is and with an empty one, and times the plan worker's round trips; ``__main__``
prints and writes the report.
"""

from sim.bench.startup.measure import run

__all__ = ["run"]
