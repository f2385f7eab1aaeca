"""``python -m bezier.bench``: the paper's Tables 1a, 1b, 2a and 2b, re-run beside its numbers.

For each scenario and trajectory resolution the planners below plan from ``PARK`` to ``GOAL``
``repeats`` times; the methods are interleaved inside the repeat loop so they see the same machine
load, and each cell is the median wall time (``time.perf_counter``) of ``planner.plan`` (planners
are constructed outside the timed region, afresh for every run):

    bezier        BezierPlanner(variant="improved"), ours (the default)
    bezier_paper  BezierPlanner(variant="paper"), the paper's control-point placement
    global_paper  GlobalPlanner(method="paper"): full C-space grid, then the straight candidates
    global        GlobalPlanner(method="auto"), ours (the default)
    ompl          OmplPlanner RRT-Connect: set-up + solve + simplify, Python validity callback,
                  OMPL's discrete motion checks at the resolution
    ompl_cert     the same with one batched certify_path per motion (motion_check="certified")

A run that raises PlanningError is a failure; a returned trajectory is also checked against the
planner contract (start, goal modulo 2 pi, joint step, certify_path) outside the timer. The paper's
claims and the project's targets are evaluated from the data. Reports go to
``<out-dir>/bench-paper.{md,json,png}`` and ``bench-paper-scenes.png`` (plots need matplotlib).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bezier import paper
from bezier.planner import BezierPlanner
from elastic.certify import certify_path
from elastic.cspace import GlobalPlanner
from elastic.errors import ElasticError, InputError, PlanningError, UnknownOptionError
from elastic.scene import Scene
from elastic.trajectory import Trajectory
from sim.bench.report import format_markdown, format_plain, machine_info

METHODS: tuple[str, ...] = (
    "bezier",
    "bezier_paper",
    "global_paper",
    "global",
    "ompl",
    "ompl_cert",
)
OMPL_METHODS: tuple[str, ...] = ("ompl", "ompl_cert")
LABELS: dict[str, str] = {
    "bezier": "Bezier (ours)",
    "bezier_paper": "Bezier (paper variant)",
    "global_paper": "global (paper method)",
    "global": "global (ours, auto)",
    "ompl": "OMPL RRTConnect",
    "ompl_cert": "OMPL RRTConnect, certified motions",
}
QUICK_RESOLUTIONS: tuple[int, ...] = (5, 20)
CLOCKS: tuple[str, ...] = ("wall", "cpu")
FINE_RESOLUTIONS_DEG = 5  # the paper's "fine resolutions (<5 degrees)"

PlannerFactory = Callable[[float, int], Any]


def _factories(ompl_time_limit: float) -> dict[str, PlannerFactory]:
    """``method -> (resolution_deg, repeat) -> planner``; OMPL is seeded with ``repeat``."""
    arm = paper.ARM

    def ompl(motion_check: str) -> PlannerFactory:
        from elastic.ompl_planner import OmplPlanner

        return lambda res, rep: OmplPlanner(
            arm, res, time_limit=ompl_time_limit, seed=rep, motion_check=motion_check
        )

    out: dict[str, PlannerFactory] = {
        "bezier": lambda res, rep: BezierPlanner(arm, res),
        "bezier_paper": lambda res, rep: BezierPlanner(arm, res, variant="paper"),
        "global_paper": lambda res, rep: GlobalPlanner(arm, res, method="paper"),
        "global": lambda res, rep: GlobalPlanner(arm, res),
    }
    if ompl_time_limit > 0:
        out["ompl"] = ompl("discrete")
        out["ompl_cert"] = ompl("certified")
    return out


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
            "median_s": _finite_or_none(chosen),
            "wall_median_s": _finite_or_none(self.median_s),
            "cpu_median_s": _finite_or_none(self.cpu_median_s),
            "times_s": self.times_s,
            "cpu_s": self.cpu_s,
            "successes": self.successes,
            "runs": len(self.ok),
            "rows": self.rows,
            "errors": sorted(set(self.errors)),
        }


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def contract_violation(
    traj: Trajectory, start: np.ndarray, goal: np.ndarray, res_deg: float, scene: Scene
) -> str | None:
    """Why ``traj`` breaks the planner contract, or ``None`` when it satisfies it."""
    q = traj.configs
    if not np.allclose(q[0], start, atol=1e-9):
        return "does not start at start"
    turns = (q[-1] - goal) / (2 * math.pi)
    if not np.allclose(turns, np.round(turns), atol=1e-9):
        return "does not end at goal (mod 2 pi)"
    if traj.max_step > math.radians(res_deg) * (1 + 1e-9):
        return f"joint step {math.degrees(traj.max_step):.3g} deg > resolution {res_deg} deg"
    cert = certify_path(paper.ARM, scene, q)
    if not cert.ok:
        return f"not certified collision-free (segment {cert.bad_segment})"
    return None


def run_cell(
    factories: dict[str, PlannerFactory], scene: Scene, res_deg: float, repeats: int
) -> dict[str, Cell]:
    """All methods on one scene at one resolution, interleaved inside the repeat loop."""
    cells = {m: Cell() for m in factories}
    for rep in range(repeats):
        for method, make in factories.items():
            planner = make(res_deg, rep)
            c0, t0 = time.process_time(), time.perf_counter()
            try:
                traj = planner.plan(paper.PARK, paper.GOAL, scene)
            except PlanningError as exc:
                elapsed = time.perf_counter() - t0
                cells[method].times_s.append(elapsed)
                cells[method].cpu_s.append(time.process_time() - c0)
                cells[method].ok.append(False)
                cells[method].errors.append(f"{type(exc).__name__}: {exc.reason}")
                continue
            elapsed = time.perf_counter() - t0
            cell = cells[method]
            cell.times_s.append(elapsed)
            cell.cpu_s.append(time.process_time() - c0)
            why = contract_violation(traj, paper.PARK, paper.GOAL, res_deg, scene)
            cell.ok.append(why is None)
            if why is not None:
                cell.errors.append(f"contract: {why}")
            elif cell.trajectory is None:
                cell.trajectory, cell.rows = traj, len(traj)
    return cells


def _ratio(num: float, den: float) -> float:
    return num / den if den > 0 and math.isfinite(num) and math.isfinite(den) else math.nan


def _ours(entry: dict[str, Any], method: str) -> float:
    """The median (s) of a method in a result entry, NaN when absent or failed in every run."""
    cell = entry["ours"].get(method)
    if cell is None or cell["successes"] == 0 or cell["median_s"] is None:
        return math.nan
    return float(cell["median_s"])


def ratios(entry: dict[str, Any]) -> dict[str, float | None]:
    """Our ratios of medians beside the paper's Global / Bezier."""
    b, gp, g, o = (_ours(entry, m) for m in ("bezier", "global_paper", "global", "ompl"))
    return {
        "paper_global_over_bezier": entry["paper"]["global_over_bezier"],
        "global_paper_over_bezier": _finite_or_none(_ratio(gp, b)),
        "ompl_over_bezier": _finite_or_none(_ratio(o, b)),
        "ompl_over_global": _finite_or_none(_ratio(o, g)),
    }


# ---------------------------------------------------------------------------------------------
# Claims of the paper and the project's targets, computed from the data


def _times(
    results: dict[str, Any], bez: str, glob: str, source: str
) -> dict[tuple[str, int], tuple[float, float]]:
    """``(scene, res) -> (bezier_s, global_s)`` for the paper's numbers or ours."""
    out = {}
    for name, per_res in results["scenes"].items():
        for res, entry in per_res.items():
            if source == "paper":
                out[name, int(res)] = (entry["paper"]["bezier_s"], entry["paper"]["global_s"])
            else:
                out[name, int(res)] = (_ours(entry, bez), _ours(entry, glob))
    return out


def _slope(res: Sequence[int], t: Sequence[float]) -> float:
    """Least-squares exponent p of ``t ~ (1 / res)^p`` (log-log fit)."""
    x, y = np.log(1.0 / np.asarray(res, float)), np.log(np.asarray(t, float))
    ok = np.isfinite(y)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(x[ok], y[ok], 1)[0])


def claims(results: dict[str, Any], source: str, bez: str = "bezier") -> list[dict[str, Any]]:
    """The paper's four claims, checked on its own tables (``source="paper"``) or on ours."""
    t = _times(results, bez, "global_paper", source)
    out: list[dict[str, Any]] = []
    faster = [k for k, (b, g) in t.items() if not b < g]
    out.append(
        {
            "claim": "Bezier faster than global at all resolutions",
            "holds": not faster,
            "detail": f"{len(t) - len(faster)}/{len(t)} cases faster"
            + (f"; not faster: {_cases(faster)}" if faster else ""),
        }
    )
    not_half = [k for k, (b, g) in t.items() if not b < 0.5 * g]
    out.append(
        {
            "claim": "Bezier under half the global time in all but two cases",
            "holds": len(not_half) <= 2,
            "detail": f"{len(not_half)} cases not under half"
            + (f": {_cases(not_half)}" if not_half else ""),
        }
    )
    fine = sorted({r for _, r in t if r < FINE_RESOLUTIONS_DEG})
    worst = math.inf
    for r in fine:
        for many in ("2a", "2b"):
            for one in ("1a", "1b"):
                if (many, r) in t and (one, r) in t:
                    worst = min(worst, _ratio(t[many, r][0], t[one, r][0]))
    out.append(
        {
            "claim": "Bezier time more than doubles at fine resolutions (<5 deg) with 4 obstacles",
            "holds": bool(fine) and worst > 2 if math.isfinite(worst) else None,
            "detail": (
                f"smallest ratio Bezier(2a|2b) / Bezier(1a|1b) at {fine} deg: {worst:.2f}"
                if fine and math.isfinite(worst)
                else "no resolution < 5 deg in this run"
            ),
        }
    )
    slopes = {}
    for name in results["scenes"]:
        rs = sorted(r for s, r in t if s == name)
        slopes[name] = _slope(rs, [t[name, r][1] for r in rs])
    finite = [p for p in slopes.values() if math.isfinite(p)]
    out.append(
        {
            "claim": "global time roughly quadratic in 1/resolution (fit exponent in [1.6, 2.4])",
            "holds": bool(finite) and all(1.6 <= p <= 2.4 for p in finite) if finite else None,
            "detail": "exponents " + ", ".join(f"{k}: {p:.2f}" for k, p in slopes.items()),
        }
    )
    return out


def _cases(keys: list[tuple[str, int]]) -> str:
    return ", ".join(f"{s}@{r}" for s, r in sorted(keys))


def targets(results: dict[str, Any]) -> list[dict[str, Any]]:
    """The project's speed targets at 1 degree, with the measured ratios."""
    out: list[dict[str, Any]] = []
    scenes = results["scenes"]
    at1 = {name: per_res.get("1") for name, per_res in scenes.items()}
    if not all(at1.values()):
        return [{"target": "1-degree targets", "holds": None, "detail": "1 deg not in this run"}]

    def verdict(name: str, values: dict[str, float], ok: Callable[[float], bool]) -> None:
        finite = {k: v for k, v in values.items() if math.isfinite(v)}
        holds = len(finite) == len(values) and all(ok(v) for v in finite.values())
        detail = ", ".join(f"{k}: {v:.4g}" for k, v in values.items())
        out.append({"target": name, "holds": holds if finite else None, "detail": detail})

    b = {k: _ours(e, "bezier") for k, e in at1.items()}
    g = {k: _ours(e, "global") for k, e in at1.items()}
    gp = {k: _ours(e, "global_paper") for k, e in at1.items()}
    for method in OMPL_METHODS:
        if all(method in e["ours"] for e in at1.values()):
            o = {k: _ours(e, method) for k, e in at1.items()}
            verdict(
                f"Bezier at 1 deg <= 1/10 of {method} (ratio {method}/Bezier >= 10)",
                {k: _ratio(o[k], b[k]) for k in at1},
                lambda r: r >= 10,
            )
            verdict(
                f"default global at 1 deg <= {method} (ratio {method}/global >= 1)",
                {k: _ratio(o[k], g[k]) for k in at1},
                lambda r: r >= 1,
            )
    verdict(
        "paper's global at 1 deg under 5 ms (median, ms)",
        {k: 1e3 * v for k, v in gp.items()},
        lambda ms: ms < 5.0,
    )
    return out


# ---------------------------------------------------------------------------------------------
# Machine information and output


def _fmt_ms(x: float | None) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{1e3 * x:.3f}" if x < 0.01 else f"{1e3 * x:.2f}" if x < 1 else f"{1e3 * x:.0f}"


def _fmt_ratio(x: float | None) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{x:.3g}"


def _cell_text(entry: dict[str, Any], method: str) -> str:
    cell = entry["ours"].get(method)
    if cell is None:
        return "n/a"
    if cell["successes"] == 0:
        return "FAIL"
    text = _fmt_ms(cell["median_s"])
    return (
        text
        if cell["successes"] == cell["runs"]
        else f"{text} ({cell['successes']}/{cell['runs']})"
    )


def scene_table(
    name: str, per_res: dict[str, Any], methods: Sequence[str]
) -> tuple[list[str], list[list[str]]]:
    """Header and rows of one scenario's table (paper's times in s, ours in ms)."""
    head = ["res deg", "paper Bez s", "paper Glob s", "paper G/B"]
    head += [f"{m} ms" for m in methods]
    head += ["Gpaper/B", "ompl/B", "ompl/G"]
    rows = []
    for res, entry in per_res.items():
        p, r = entry["paper"], entry["ratios"]
        row = [
            res,
            f"{p['bezier_s']:.4f}",
            f"{p['global_s']:.4f}",
            f"{p['global_over_bezier']:.1f}",
        ]
        row += [_cell_text(entry, m) for m in methods]
        row += [
            _fmt_ratio(r["global_paper_over_bezier"]),
            _fmt_ratio(r["ompl_over_bezier"]),
            _fmt_ratio(r["ompl_over_global"]),
        ]
        rows.append(row)
    return head, rows


def _verdict_lines(items: list[dict[str, Any]], key: str) -> list[str]:
    word = {True: "HOLDS", False: "FAILS", None: "n/a"}
    return [f"[{word[it['holds']]}] {it[key]}: {it['detail']}" for it in items]


def report_text(results: dict[str, Any], markdown: bool) -> str:
    """The whole report: tables per scenario, claims and targets."""
    fmt = format_markdown if markdown else format_plain
    methods = results["config"]["methods"]
    out = []
    h = "## " if markdown else ""
    if markdown:
        out += ["# The paper's Tables 1a-2b, reproduced", ""]
        out += [f"Command: `{results['config']['command']}`", ""]
        m = results["machine"]
        out += [
            f"Machine: {m['cpu']} ({m['cpu_count']} CPUs), {m['platform']}; Python {m['python']},"
            f" numpy {m['numpy']}, ompl {m['ompl']}; {m['date']}; commit {m['git_commit']}.",
            "",
            f"Paper: {results['paper']['platform']}.",
            "",
            f"Ours: median {results['config']['clock']} time of {results['config']['repeats']}"
            " runs per cell, methods interleaved; ms. `FAIL` = every run raised PlanningError"
            " or broke the planner contract;"
            " `(k/r)` = k of r runs succeeded. Methods: "
            + "; ".join(f"`{k}` {LABELS[k]}" for k in methods)
            + ".",
            "",
        ]
    if not markdown:
        cfg = results["config"]
        out += [
            f"Paper: mean of 5 runs, s. Ours: median {cfg['clock']} time of {cfg['repeats']} runs,"
            " ms; FAIL = every run failed, (k/r) = k of r succeeded.",
            "",
        ]
    for name, per_res in results["scenes"].items():
        head, rows = scene_table(name, per_res, methods)
        out += [f"{h}Table {name}", "", fmt(head, rows), ""]
    for title, key, items in (
        ("The paper's claims on its own tables", "claim", results["claims"]["paper"]),
        (
            "The paper's claims on our data (Bezier ours vs global paper method)",
            "claim",
            results["claims"]["ours"],
        ),
        (
            "The same with the paper's Bezier variant",
            "claim",
            results["claims"]["ours_paper_variant"],
        ),
        ("Targets", "target", results["targets"]),
    ):
        out += [f"{h}{title}", ""]
        lines = _verdict_lines(items, key)
        out += [f"- {x}" for x in lines] if markdown else lines
        out.append("")
    errors = _error_summary(results)
    if errors:
        out += [f"{h}Failures", ""]
        out += [f"- {x}" for x in errors] if markdown else errors
        out.append("")
    if results.get("notes"):
        out += [f"{h}Notes", ""] + [f"- {x}" if markdown else x for x in results["notes"]] + [""]
    return "\n".join(out)


def _error_summary(results: dict[str, Any]) -> list[str]:
    lines = []
    for name, per_res in results["scenes"].items():
        for res, entry in per_res.items():
            for method, cell in entry["ours"].items():
                for err in cell["errors"]:
                    lines.append(f"{name} @ {res} deg, {method}: {err}")
    return lines


# ---------------------------------------------------------------------------------------------
# The program


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m bezier.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=None, help="runs per cell (default 5; quick 1)")
    ap.add_argument(
        "--resolutions",
        default=None,
        help="comma-separated degrees (default: the paper's 13; quick: 5,20)",
    )
    ap.add_argument("--scenes", default=",".join(paper.SCENARIOS), help="comma-separated names")
    ap.add_argument("--quick", action="store_true", help="1 repeat at 5 and 20 degrees")
    ap.add_argument("--no-ompl", action="store_true", help="skip the OMPL baselines")
    ap.add_argument("--ompl-time-limit", type=float, default=10.0, help="OMPL solve budget (s)")
    ap.add_argument(
        "--clock",
        choices=CLOCKS,
        default="wall",
        help="medians of wall time (perf_counter, default) or process CPU time (process_time)",
    )
    ap.add_argument("--no-plots", action="store_true", help="skip the matplotlib figures")
    ap.add_argument("--json", default=None, help="JSON path (default <out-dir>/bench-paper.json)")
    ap.add_argument("--out-dir", default="logs", help="report directory (default logs)")
    return ap.parse_args(argv)


def _int_list(text: str, name: str) -> tuple[int, ...]:
    try:
        values = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError as exc:
        raise InputError(f"--{name} must be comma-separated integers, got {text!r}") from exc
    if not values:
        raise InputError(f"--{name} is empty")
    return values


def run(
    scenes: Sequence[str],
    resolutions: Sequence[int],
    repeats: int,
    use_ompl: bool,
    ompl_time_limit: float = 10.0,
    progress: Callable[[str], None] | None = None,
    clock: str = "wall",
) -> tuple[dict[str, Any], dict[str, dict[int, dict[str, Cell]]]]:
    """Run the benchmark; returns ``(results as JSON-ready dict, raw cells)``.

    ``clock`` ("wall" or "cpu") chooses the medians behind the tables, ratios, claims and
    targets; both are recorded.
    """
    if clock not in CLOCKS:
        raise UnknownOptionError("clock", clock, CLOCKS)
    unknown_scene = [s for s in scenes if s not in paper.SCENARIOS]
    if unknown_scene:
        raise InputError(f"unknown scenes {unknown_scene}; valid: {', '.join(paper.SCENARIOS)}")
    unknown_res = [r for r in resolutions if r not in paper.RESOLUTIONS_DEG]
    if unknown_res:
        raise InputError(
            f"resolutions {unknown_res} are not in the paper's tables; valid: "
            f"{', '.join(map(str, paper.RESOLUTIONS_DEG))}"
        )
    if repeats < 1:
        raise InputError(f"--repeats must be >= 1, got {repeats}")
    notes: list[str] = []
    factories = _factories(ompl_time_limit if use_ompl else 0.0)
    if use_ompl:
        try:
            from elastic.ompl_planner import import_ompl

            import_ompl()
        except ImportError as exc:
            notes.append(f"OMPL baselines skipped: {exc}")
            factories = {k: v for k, v in factories.items() if k not in OMPL_METHODS}
    # Warm-up (imports, first-call allocations), untimed.
    warm = paper.SCENARIOS[scenes[0]]
    for make in factories.values():
        try:
            make(float(resolutions[-1]), 0).plan(paper.PARK, paper.GOAL, warm)
        except ElasticError:
            pass
    raw: dict[str, dict[int, dict[str, Cell]]] = {}
    out_scenes: dict[str, Any] = {}
    for name in scenes:
        scene = paper.SCENARIOS[name]
        raw[name], out_scenes[name] = {}, {}
        for res in resolutions:
            cells = run_cell(factories, scene, float(res), repeats)
            raw[name][res] = cells
            pb, pg = paper.PAPER_TABLES[name][res]
            entry = {
                "paper": {"bezier_s": pb, "global_s": pg, "global_over_bezier": pg / pb},
                "ours": {m: c.to_json(clock) for m, c in cells.items()},
            }
            entry["ratios"] = ratios(entry)
            out_scenes[name][str(res)] = entry
            if progress is not None:
                progress(
                    f"{name} {res:>2} deg: "
                    + ", ".join(f"{m} {_cell_text(entry, m)}" for m in cells)
                    + " ms"
                )
    wall = sum(sum(c.times_s) for per in raw.values() for cs in per.values() for c in cs.values())
    cpu = sum(sum(c.cpu_s) for per in raw.values() for cs in per.values() for c in cs.values())
    load = _ratio(wall, cpu)
    notes.append(
        f"wall/CPU time over all timed runs: {load:.2f} (about 1 on an idle machine; larger when "
        "the process waited for a CPU, i.e. the timings are inflated by other load)"
    )
    results: dict[str, Any] = {
        "wall_over_cpu": _finite_or_none(load),
        "config": {
            "repeats": repeats,
            "clock": clock,
            "resolutions_deg": list(resolutions),
            "scenes": list(scenes),
            "methods": list(factories),
            "ompl_time_limit_s": ompl_time_limit if use_ompl else None,
            "start": paper.PARK.tolist(),
            "goal": paper.GOAL.tolist(),
        },
        "paper": {"platform": getattr(paper, "PAPER_PLATFORM", getattr(paper, "PLATFORM", ""))},
        "machine": machine_info(),
        "scenes": out_scenes,
        "notes": notes,
    }
    results["claims"] = {
        "paper": claims(results, "paper"),
        "ours": claims(results, "ours", "bezier"),
        "ours_paper_variant": claims(results, "ours", "bezier_paper"),
    }
    results["targets"] = targets(results)
    return results, raw


def main(argv: Sequence[str] | None = None) -> int:
    """The command-line program; returns the exit status."""
    args = _parse(argv)
    repeats = args.repeats if args.repeats is not None else (1 if args.quick else 5)
    if args.resolutions is not None:
        resolutions = _int_list(args.resolutions, "resolutions")
    else:
        resolutions = QUICK_RESOLUTIONS if args.quick else paper.RESOLUTIONS_DEG
    scenes = tuple(s.strip() for s in args.scenes.split(",") if s.strip())
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    def progress(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    results, raw = run(
        scenes, resolutions, repeats, not args.no_ompl, args.ompl_time_limit, progress, args.clock
    )
    results["config"]["command"] = "python -m bezier.bench " + " ".join(
        sys.argv[1:] if argv is None else list(argv)
    )
    if not args.no_plots:
        try:
            from bezier import figures

            figures.plot_times(results, out_dir / "bench-paper.png")
            figures.plot_scenes(raw, out_dir / "bench-paper-scenes.png")
        except ImportError as exc:
            results["notes"].append(f"plots skipped: {exc}")
    json_path = Path(args.json) if args.json else out_dir / "bench-paper.json"
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(results, indent=1, allow_nan=False))
    (out_dir / "bench-paper.md").write_text(report_text(results, markdown=True))
    print(report_text(results, markdown=False))
    print(f"wrote {json_path} and {out_dir / 'bench-paper.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
