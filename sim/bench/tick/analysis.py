"""The tick benchmark's analysis: scaling slopes, pooled planner times and the targets.

Targets (computed from the data; issue 11): with :data:`~sim.bench.tick.measure.PAPER_ROW` (4)
moving obstacles, for each N, ``Replanner.step`` p50 <= 1/:data:`RATIO_TARGET` of OMPL's
from-scratch p50 measured in the same cell, and ``Replanner.step`` p99 < :data:`P99_TARGET_US`;
``ElasticStrip.update`` p99 below :data:`STRIP_P99_TARGETS_US` in the cells it names (where they
were run); the cost grows
no worse than linearly: log-log slopes of p50 against the mean node count (fixed M) and against
M (fixed N), fitted on the largest :data:`TAIL_POINTS` points of each line ("tail"; the
full-range fit is reported too), are <= :data:`SLOPE_TARGET`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sim.bench.tick.measure import LABELS, PAPER_ROW, PLANNERS, cell_key

RATIO_TARGET = 20.0
P99_TARGET_US = 1000.0
STRIP_P99_TARGETS_US: dict[tuple[int, int], float] = {(4, 20): 500.0, (100, 200): 1000.0}
"""``(M obstacles, N nodes) -> ElasticStrip.update p99 bound (us)``."""
SLOPE_TARGET = 1.1
TAIL_POINTS = 3


def loglog_slope(x: Sequence[float | None], y: Sequence[float | None]) -> float | None:
    """Least-squares slope of ``log y`` against ``log x`` (None with < 2 usable points)."""
    pts = [(a, b) for a, b in zip(x, y, strict=True) if a and b and a > 0 and b > 0]
    if len(pts) < 2 or len({a for a, _ in pts}) < 2:
        return None
    lx, ly = np.log([a for a, _ in pts]), np.log([b for _, b in pts])
    return float(np.polyfit(lx, ly, 1)[0])


def _fits(xs: Sequence[float | None], ys: Sequence[float | None]) -> dict[str, float | None]:
    return {
        "full": loglog_slope(xs, ys),
        "tail": loglog_slope(xs[-TAIL_POINTS:], ys[-TAIL_POINTS:]),
    }


def slopes(results: dict[str, Any]) -> dict[str, Any]:
    """Log-log slopes of p50 vs mean nodes (per M) and vs M (per N), full range and tail."""
    cells = results["cells"]
    nodes, obstacles = results["config"]["nodes"], results["config"]["obstacles"]
    out: dict[str, Any] = {}
    for what in ("strip", "replanner"):
        vs_nodes = {
            str(m): _fits(
                [cells[cell_key(m, n)][what]["mean_nodes"] for n in nodes],
                [cells[cell_key(m, n)][what]["p50_us"] for n in nodes],
            )
            for m in obstacles
        }
        vs_obs = {
            str(n): _fits(
                [float(m) for m in obstacles],
                [cells[cell_key(m, n)][what]["p50_us"] for m in obstacles],
            )
            for n in nodes
        }
        out[what] = {"vs_nodes": vs_nodes, "vs_obstacles": vs_obs}
    return out


def pooled_planners(results: dict[str, Any]) -> list[dict[str, Any]]:
    """The from-scratch planners pooled over the N cells of each obstacle count M: one row per
    (M, kind) that ran, with ``runs``, ``failures``, ``p50_ms``, ``p99_ms``, ``cpu_p50_ms``."""
    rows = []
    for m in results["config"]["obstacles"]:
        for kind in PLANNERS:
            entries = [
                c["planners"][kind]
                for c in results["cells"].values()
                if c["obstacles"] == m and kind in c["planners"]
            ]
            wall = [x for e in entries for x in e["wall_us"]]
            cpu = [x for e in entries for x in e["cpu_us"]]
            if not wall:
                continue
            rows.append(
                {
                    "obstacles": m,
                    "kind": kind,
                    "runs": len(wall),
                    "failures": sum(e["failures"] for e in entries),
                    "p50_ms": float(np.percentile(wall, 50)) / 1e3,
                    "p99_ms": float(np.percentile(wall, 99)) / 1e3,
                    "cpu_p50_ms": float(np.percentile(cpu, 50)) / 1e3,
                }
            )
    return rows


def _ratio_target(n: int, rep: dict[str, Any], ompl: dict[str, Any] | None) -> dict[str, Any]:
    name = f"M={PAPER_ROW}, N={n}: Replanner.step p50 <= OMPL p50 / {RATIO_TARGET:g}"
    if ompl is None or not ompl["p50_us"]:
        return {"name": name, "holds": None, "detail": "OMPL not run", "ratio": None}
    ratio = ompl["p50_us"] / rep["p50_us"]
    return {
        "name": name,
        "holds": bool(ratio >= RATIO_TARGET),
        "ratio": ratio,
        "detail": f"OMPL 5 deg p50 {ompl['p50_us'] / 1e3:.2f} ms / Replanner.step "
        f"p50 {rep['p50_us'] / 1e3:.3f} ms = {ratio:.1f}x",
    }


def _p99_target(n: int, rep: dict[str, Any]) -> dict[str, Any]:
    return {
        "name": f"M={PAPER_ROW}, N={n}: Replanner.step p99 < {P99_TARGET_US / 1e3:g} ms",
        "holds": bool(rep["p99_us"] < P99_TARGET_US),
        "detail": f"p99 {rep['p99_us'] / 1e3:.3f} ms (p50 {rep['p50_us'] / 1e3:.3f} ms; "
        f"CPU p99 {rep['cpu_p99_us'] / 1e3:.3f} ms, p50 {rep['cpu_p50_us'] / 1e3:.3f} ms)",
    }


def _strip_targets(cells: dict[str, Any]) -> list[dict[str, Any]]:
    out = []
    for (m, n), bound in STRIP_P99_TARGETS_US.items():
        cell = cells.get(cell_key(m, n))
        if cell is None:
            continue
        s = cell["strip"]
        out.append(
            {
                "name": f"M={m}, N={n}: ElasticStrip.update p99 < {bound / 1e3:g} ms",
                "holds": bool(s["p99_us"] < bound),
                "detail": f"p99 {s['p99_us'] / 1e3:.3f} ms (p50 {s['p50_us'] / 1e3:.3f} ms; "
                f"CPU p99 {s['cpu_p99_us'] / 1e3:.3f} ms, p50 {s['cpu_p50_us'] / 1e3:.3f} ms)",
            }
        )
    return out


def _slope_targets(sl: dict[str, Any], what: str) -> list[dict[str, Any]]:
    out = []
    for axis, label in (("vs_nodes", "nodes at M="), ("vs_obstacles", "obstacles at N=")):
        tails = {k: v["tail"] for k, v in sl[axis].items() if v["tail"] is not None}
        if not tails:
            continue
        worst = max(tails, key=lambda k: tails[k])
        text = ", ".join(f"{k}: {v:.2f}" for k, v in tails.items())
        out.append(
            {
                "name": f"{LABELS[what]} p50 grows <= linearly in {axis[3:]} "
                f"(tail log-log slope <= {SLOPE_TARGET})",
                "holds": bool(tails[worst] <= SLOPE_TARGET),
                "detail": f"worst {label}{worst}: {tails[worst]:.2f}; all: {text}",
            }
        )
    return out


def targets(results: dict[str, Any]) -> list[dict[str, Any]]:
    """The benchmark's targets, each ``{name, holds (True/False/None), detail}``."""
    cells = results["cells"]
    out: list[dict[str, Any]] = []
    for n in results["config"]["nodes"]:
        cell = cells.get(cell_key(PAPER_ROW, n))
        if cell is None:
            continue
        rep = cell["replanner"]
        out += [_ratio_target(n, rep, cell["planners"].get("ompl_5")), _p99_target(n, rep)]
    out += _strip_targets(cells)
    for what in ("strip", "replanner"):
        out += _slope_targets(results["slopes"][what], what)
    return out


def analyse(results: dict[str, Any]) -> dict[str, Any]:
    """``results`` with ``slopes`` and ``targets`` added (in place); returns it."""
    results["slopes"] = slopes(results)
    results["targets"] = targets(results)
    return results
