"""``python -m sim.bench.startup``: the arm's first motion after a controller is built, with the
kernel cache as it is and empty, and the plan worker's round trips.

Issue 19's targets: first motion within 50 ms of simulated time after the first ``step()`` in
both cache states; nothing compiled inside the control loop; the worker's first request as fast
as the others; its round trip <= 2 ms at p99. Writes ``<out-dir>/bench-startup.md`` and
``.json``; exit status 0 after a run (the targets are reported, not enforced), 2 for bad usage.

Example::

    python -m sim.bench.startup --repeats 5 --empty-repeats 1 --requests 200
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from sim.bench.cli import command_line, publish
from sim.bench.report import format_markdown, machine_line, verdict
from sim.bench.startup.measure import CACHES, quantiles, run

PROG = "python -m sim.bench.startup"
FIRST_MOTION_S = 0.05
ROUND_TRIP_P99_S = 0.002
FIRST_OVER_REST = 1.5  # the first round trip over the median of the others, at most


def _f(x: float, scale: float = 1.0, digits: int = 2) -> str:
    return "-" if not math.isfinite(x) else f"{x * scale:.{digits}f}"


def report(res: dict[str, Any]) -> str:
    """The Markdown report."""
    head = ["kernel cache", "run", "import s", "controller built s", "first step ms",
            "first motion s (simulated)", "kernels specialised in the loop"]  # fmt: skip
    rows, verdicts = [], []
    for cache in CACHES:
        probes = res["probes"][cache]
        for i, p in enumerate(probes):
            rows.append([cache, str(i + 1), _f(p["import_s"]), _f(p["build_s"]),
                         _f(p["first_step_ms"], 1, 1), _f(p["first_motion_s"], 1, 3),
                         ", ".join(sorted(p["loop_specialisations"])) or "none"])  # fmt: skip
        if probes:
            worst = max(p["first_motion_s"] for p in probes)
            verdicts.append(verdict(
                worst <= FIRST_MOTION_S, f"first motion within 50 ms, kernel cache {cache}",
                f"at most {_f(worst, 1e3, 0)} ms over {len(probes)} runs",
            ))  # fmt: skip
            loop = [k for p in probes for k in p["loop_specialisations"]]
            verdicts.append(verdict(not loop, f"nothing compiled in the loop, cache {cache}",
                                    ", ".join(sorted(set(loop))) or "none"))  # fmt: skip
    rt = res["round_trips"]
    q = {k: quantiles(v) for k, v in rt.items()}
    trip_rows = [[name, *(_f(q[key][s], 1e3) for s in ("first", "p50", "p99", "max"))]
                 for name, key in (("round trip", "round_trip_s"), ("plan in the worker", "plan_s"),
                                   ("overhead", "overhead_s"))]  # fmt: skip
    verdicts.append(verdict(q["round_trip_s"]["p99"] <= ROUND_TRIP_P99_S,
                            "the worker's round trip <= 2 ms at p99",
                            f"{_f(q['round_trip_s']['p99'], 1e3)} ms"))  # fmt: skip
    first = q["round_trip_s"]["first"]
    rest = quantiles(rt["round_trip_s"][1:] or rt["round_trip_s"])["p50"]
    verdicts.append(verdict(
        first <= FIRST_OVER_REST * rest,
        f"the worker's first request as fast as the others (<= {FIRST_OVER_REST:g}x their median)",
        f"first {_f(first, 1e3)} ms, the others' median {_f(rest, 1e3)} ms",
    ))  # fmt: skip
    return "\n".join([
        "# Start-up: the first motion, and the plan worker's round trips", "",
        f"Command: `{res.get('command', PROG)}`", "", machine_line(res["machine"]), "",
        format_markdown(head, rows), "",
        "The demo's first leg (moving world, seed = run - 1, the paper's arm, plans beside the "
        "loop) under measured latency, each run a fresh process; 'empty': a fresh "
        "NUMBA_CACHE_DIR, every kernel compiled. First motion: simulated time from the first "
        "step() to the first tick that moves the arm.", "",
        f"## Plan worker round trips ({res['requests']} Bezier plans at 5 deg, one at a time; ms)",
        "", format_markdown(["", "first", "p50", "p99", "max"], trip_rows), "",
        "Overhead: the round trip less the plan's own time in the worker (pickling both ways, "
        "the pipe, the strip the worker builds on the plan).", "",
        *verdicts, "",
    ])  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows every default)."""
    ap = argparse.ArgumentParser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5, help="runs with the cache as is (5)")
    ap.add_argument("--empty-repeats", type=int, default=1, help="runs with an empty cache (1)")
    ap.add_argument("--requests", type=int, default=200, help="plan requests timed (200)")
    ap.add_argument("--out-dir", type=Path, default=Path("logs"), help="report directory (logs)")
    return ap


def main(argv: list[str] | None = None) -> int:
    """The command-line program; returns the exit status (2 for bad usage, one line)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.empty_repeats < 0 or args.requests < 1:
        parser.error("--repeats and --requests must be >= 1, --empty-repeats >= 0")
    res = run(args.repeats, args.empty_repeats, args.requests,
              progress=lambda line: print(line, file=sys.stderr))  # fmt: skip
    res["command"] = command_line(PROG, argv)
    publish(args.out_dir, "bench-startup", report(res), res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
