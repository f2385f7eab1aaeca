"""What every benchmark's report shares: tables, verdict lines, provenance, files and plots.

The figures are in :mod:`sim.bench.report.plots`, which imports matplotlib only when one is drawn.
"""

from sim.bench.report.files import write_json, write_text
from sim.bench.report.provenance import machine_info, machine_line
from sim.bench.report.tables import (
    CLAIM_MARKS,
    TARGET_MARKS,
    format_markdown,
    format_plain,
    verdict,
)

__all__ = [
    "CLAIM_MARKS",
    "TARGET_MARKS",
    "format_markdown",
    "format_plain",
    "machine_info",
    "machine_line",
    "verdict",
    "write_json",
    "write_text",
]
