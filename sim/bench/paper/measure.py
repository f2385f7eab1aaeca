"""The paper benchmark's measurement: every planner on every scene and resolution, timed.

For each scenario and trajectory resolution the planners of :mod:`~sim.bench.paper.methods` plan
from ``PARK`` to ``GOAL`` ``repeats`` times; the methods are interleaved inside the repeat loop so
they see the same machine load, and each cell is the median time of ``planner.plan`` on the
chosen clock (wall, ``time.perf_counter``, or process CPU, ``time.process_time``; both are kept).
Planners are constructed outside the timed region, afresh for every run.

A run that raises PlanningError is a failure; a returned trajectory is also checked against the
planner contract (start, goal as given, or modulo 2 pi for the method that plans on the paper's
torus, joint step, certify_path) outside the timer.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bezier import paper
from elastic.errors import ElasticError, InputError, PlanningError, UnknownOptionError
from elastic.geometry.scene import Scene
from elastic.planners.certify import certify_path
from elastic.planners.trajectory import Trajectory
from sim.bench.paper.methods import OMPL_METHODS, WRAPPING, PlannerFactory, factories
from sim.bench.paper.text import cell_text
from sim.bench.paper.verdicts import claims, finite_or_none, ratio, ratios, targets
from sim.bench.report import machine_info

QUICK_RESOLUTIONS: tuple[int, ...] = (5, 20)
CLOCKS: tuple[str, ...] = ("wall", "cpu")

Raw = dict[str, dict[int, dict[str, "Cell"]]]
"""``raw[scene][resolution_deg][method]``: the cells of a run, with their trajectories."""


@dataclass
class Cell:
    """The runs of one method on one scenario at one resolution."""

    times_s: list[float] = field(default_factory=list)
    cpu_s: list[float] = field(default_factory=list)
    ok: list[bool] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    rows: int | None = None
    trajectory: Trajectory | None = None

    @property
    def median_s(self) -> float:
        """Median wall time (s)."""
        return float(np.median(self.times_s)) if self.times_s else math.nan

    @property
    def cpu_median_s(self) -> float:
        """Median process CPU time (s)."""
        return float(np.median(self.cpu_s)) if self.cpu_s else math.nan

    @property
    def successes(self) -> int:
        return int(sum(self.ok))

    def to_json(self, clock: str = "wall") -> dict[str, Any]:
        """``median_s`` is the median on ``clock`` ("wall" or "cpu"); both are kept."""
        chosen = self.median_s if clock == "wall" else self.cpu_median_s
        return {
            "median_s": finite_or_none(chosen),
            "wall_median_s": finite_or_none(self.median_s),
            "cpu_median_s": finite_or_none(self.cpu_median_s),
            "times_s": self.times_s,
            "cpu_s": self.cpu_s,
            "successes": self.successes,
            "runs": len(self.ok),
            "rows": self.rows,
            "errors": sorted(set(self.errors)),
        }


def contract_violation(
    traj: Trajectory,
    start: np.ndarray,
    goal: np.ndarray,
    res_deg: float,
    scene: Scene,
    wrap: bool = False,
) -> str | None:
    """Why ``traj`` breaks the planner contract, or ``None`` when it satisfies it.

    The last row must be ``goal`` as given; with ``wrap`` (a planner on the torus), ``goal``
    plus whole turns.
    """
    q = traj.configs
    if not np.allclose(q[0], start, atol=1e-9):
        return "does not start at start"
    turns = (q[-1] - goal) / (2 * math.pi)
    if wrap and not np.allclose(turns, np.round(turns), atol=1e-9):
        return "does not end at goal (mod 2 pi)"
    if not wrap and not np.allclose(q[-1], goal, atol=1e-9):
        return "does not end at goal"
    if traj.max_step > math.radians(res_deg) * (1 + 1e-9):
        return f"joint step {math.degrees(traj.max_step):.3g} deg > resolution {res_deg} deg"
    cert = certify_path(paper.ARM, scene, q)
    if not cert.ok:
        return f"not certified collision-free (segment {cert.bad_segment})"
    return None


def run_cell(
    planners: dict[str, PlannerFactory], scene: Scene, res_deg: float, repeats: int
) -> dict[str, Cell]:
    """All methods on one scene at one resolution, interleaved inside the repeat loop."""
    cells = {m: Cell() for m in planners}
    for rep in range(repeats):
        for method, make in planners.items():
            _time_one(make(res_deg, rep), scene, res_deg, cells[method], method in WRAPPING)
    return cells


def _time_one(planner: Any, scene: Scene, res_deg: float, cell: Cell, wrap: bool) -> None:
    """One timed ``planner.plan(PARK, GOAL, scene)`` into ``cell`` (contract checked after)."""
    c0, t0 = time.process_time(), time.perf_counter()
    try:
        traj = planner.plan(paper.PARK, paper.GOAL, scene)
    except PlanningError as exc:
        cell.times_s.append(time.perf_counter() - t0)
        cell.cpu_s.append(time.process_time() - c0)
        cell.ok.append(False)
        cell.errors.append(f"{type(exc).__name__}: {exc.reason}")
        return
    cell.times_s.append(time.perf_counter() - t0)
    cell.cpu_s.append(time.process_time() - c0)
    why = contract_violation(traj, paper.PARK, paper.GOAL, res_deg, scene, wrap)
    cell.ok.append(why is None)
    if why is not None:
        cell.errors.append(f"contract: {why}")
    elif cell.trajectory is None:
        cell.trajectory, cell.rows = traj, len(traj)


def check_arguments(
    scenes: Sequence[str], resolutions: Sequence[int], repeats: int, clock: str
) -> None:
    """Raise :class:`InputError` (or :class:`UnknownOptionError`) for a run that cannot be made."""
    if clock not in CLOCKS:
        raise UnknownOptionError("clock", clock, CLOCKS)
    unknown_scene = [s for s in scenes if s not in paper.SCENARIOS]
    if unknown_scene or not scenes:
        raise InputError(f"unknown scenes {unknown_scene}; valid: {', '.join(paper.SCENARIOS)}")
    unknown_res = [r for r in resolutions if r not in paper.RESOLUTIONS_DEG]
    if unknown_res or not resolutions:
        raise InputError(
            f"resolutions {unknown_res} are not in the paper's tables; valid: "
            f"{', '.join(map(str, paper.RESOLUTIONS_DEG))}"
        )
    if repeats < 1:
        raise InputError(f"--repeats must be >= 1, got {repeats}")


def _planners(
    use_ompl: bool, ompl_time_limit: float, notes: list[str]
) -> dict[str, PlannerFactory]:
    """The factories to time: OMPL's only when asked for and importable (else a note)."""
    planners = factories(ompl_time_limit if use_ompl else 0.0)
    if use_ompl:
        try:
            from elastic.planners.ompl_planner import import_ompl

            import_ompl()
        except ImportError as exc:
            notes.append(f"OMPL baselines skipped: {exc}")
            planners = {k: v for k, v in planners.items() if k not in OMPL_METHODS}
    return planners


def _warm_up(planners: dict[str, PlannerFactory], scene: Scene, res_deg: float) -> None:
    """One untimed plan per method (imports, first-call allocations)."""
    for make in planners.values():
        try:
            make(res_deg, 0).plan(paper.PARK, paper.GOAL, scene)
        except ElasticError:
            pass


def _entry(name: str, res: int, cells: dict[str, Cell], clock: str) -> dict[str, Any]:
    """The JSON entry of one scene at one resolution: the paper's times, ours, the ratios."""
    pb, pg = paper.PAPER_TABLES[name][res]
    entry: dict[str, Any] = {
        "paper": {"bezier_s": pb, "global_s": pg, "global_over_bezier": pg / pb},
        "ours": {m: c.to_json(clock) for m, c in cells.items()},
    }
    entry["ratios"] = ratios(entry)
    return entry


def _load_note(raw: Raw) -> tuple[float | None, str]:
    cells = [c for per in raw.values() for cs in per.values() for c in cs.values()]
    load = ratio(sum(sum(c.times_s) for c in cells), sum(sum(c.cpu_s) for c in cells))
    return finite_or_none(load), (
        f"wall/CPU time over all timed runs: {load:.2f} (about 1 on an idle machine; larger when "
        "the process waited for a CPU, i.e. the timings are inflated by other load)"
    )


def run(
    scenes: Sequence[str],
    resolutions: Sequence[int],
    repeats: int,
    use_ompl: bool,
    ompl_time_limit: float = 10.0,
    progress: Callable[[str], None] | None = None,
    clock: str = "wall",
) -> tuple[dict[str, Any], Raw]:
    """Run the benchmark; returns ``(results as JSON-ready dict, raw cells)``.

    ``clock`` ("wall" or "cpu") chooses the medians behind the tables, ratios, claims and
    targets; both are recorded. ``progress`` gets one line per scene and resolution.

    Raises:
        InputError: unknown scenes or clock, resolutions not in the paper's tables, repeats < 1.
    """
    check_arguments(scenes, resolutions, repeats, clock)
    notes: list[str] = []
    planners = _planners(use_ompl, ompl_time_limit, notes)
    _warm_up(planners, paper.SCENARIOS[scenes[0]], float(resolutions[-1]))
    raw: Raw = {}
    out_scenes: dict[str, Any] = {}
    for name in scenes:
        raw[name], out_scenes[name] = {}, {}
        for res in resolutions:
            cells = run_cell(planners, paper.SCENARIOS[name], float(res), repeats)
            raw[name][res] = cells
            out_scenes[name][str(res)] = entry = _entry(name, res, cells, clock)
            if progress is not None:
                progress(
                    f"{name} {res:>2} deg: "
                    + ", ".join(f"{m} {cell_text(entry, m)}" for m in cells)
                    + " ms"
                )
    load, note = _load_note(raw)
    results: dict[str, Any] = {
        "wall_over_cpu": load,
        "config": {
            "repeats": repeats,
            "clock": clock,
            "resolutions_deg": list(resolutions),
            "scenes": list(scenes),
            "methods": list(planners),
            "ompl_time_limit_s": ompl_time_limit if use_ompl else None,
            "start": paper.PARK.tolist(),
            "goal": paper.GOAL.tolist(),
        },
        "paper": {"platform": paper.PLATFORM},
        "machine": machine_info(),
        "scenes": out_scenes,
        "notes": [*notes, note],
    }
    results["claims"] = {
        "paper": claims(results, "paper"),
        "ours": claims(results, "ours", "bezier"),
        "ours_paper_variant": claims(results, "ours", "bezier_paper"),
    }
    results["targets"] = targets(results)
    return results, raw
