"""Strategy ``oracle``: the ceiling of the campaign, what any controller with the same joint speed
limit could have solved.

Per episode (:func:`solve`):

1. :mod:`~sim.bench.oracle.future`: the obstacles' motion, recorded once in the episode's world
   with the arm taken out (bitwise the real world's until the arm first touches something);
2. :mod:`~sim.bench.oracle.reach`: the sets of joint-lattice cells reachable at every tick under
   the speed limit (one cell per tick per joint: an exact dilation), through the episode's legs
   and dwell as :func:`sim.episode.run_episode` sequences them; :mod:`~sim.bench.oracle.witness`
   backtracks the earliest arrival into a path;
3. :mod:`~sim.bench.oracle.solve`: two sweeps of it. The *bound* blocks a cell only when all of
   it is in collision: when it never arrives, no controller within the speed limit succeeds
   (``oracle_feasible``). The *witness* keeps a cell only with the motion certificate's padding;
4. :mod:`~sim.bench.oracle.player`: that path replayed through ``run_episode`` in the real world
   (``oracle_success``: both goals, no contact, so the episode is proven solvable).

:mod:`~sim.bench.oracle.occupancy` is the only code that knows the arm (the paper's two links),
:mod:`~sim.bench.oracle.shapes` grows and shrinks the obstacles, and
:mod:`~sim.bench.oracle.campaign` puts the oracle into the campaign's records and report.
``python -m sim.bench.oracle`` solves one episode, or lists the episodes of a campaign JSON that
the oracle solved and a strategy did not.
"""

from sim.bench.oracle.future import ObstacleFuture, record, record_future, remove_arm
from sim.bench.oracle.player import OracleFactory, WitnessPlayer
from sim.bench.oracle.reach import Lattice, dwell_ticks
from sim.bench.oracle.solve import OracleParams, Solution, bubbles, solve
from sim.bench.oracle.witness import Path, backtrack

__all__ = [
    "Lattice",
    "ObstacleFuture",
    "OracleFactory",
    "OracleParams",
    "Path",
    "Solution",
    "WitnessPlayer",
    "backtrack",
    "bubbles",
    "dwell_ticks",
    "record",
    "record_future",
    "remove_arm",
    "solve",
]
