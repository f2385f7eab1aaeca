"""The paper benchmark (``python -m sim.bench.paper``): the paper's Tables 1a-2b beside ours.

- :mod:`~sim.bench.paper.methods`: the planners compared;
- :mod:`~sim.bench.paper.measure`: the timed runs (:func:`run`, :class:`Cell`, the contract);
- :mod:`~sim.bench.paper.verdicts`: the paper's claims and the project's targets;
- :mod:`~sim.bench.paper.text`: the report's tables and text.
"""

from sim.bench.paper.measure import CLOCKS, Cell, contract_violation, run, run_cell
from sim.bench.paper.methods import LABELS, METHODS, OMPL_METHODS, factories
from sim.bench.paper.text import report_text, scene_table
from sim.bench.paper.verdicts import claims, ratios, targets

__all__ = [
    "CLOCKS",
    "LABELS",
    "METHODS",
    "OMPL_METHODS",
    "Cell",
    "claims",
    "contract_violation",
    "factories",
    "ratios",
    "report_text",
    "run",
    "run_cell",
    "scene_table",
    "targets",
]
