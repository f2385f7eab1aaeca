"""``python -m sim.bench``: the campaign benchmark (does the elastic strip beat the alternatives?).

Seeded episodes of :func:`sim.episode.run_episode` (the loop of ``python -m sim.dynamic``, no
recording) over a grid of difficulty: obstacle mode x obstacle count x obstacle speed, for every
strategy of :mod:`sim.strategies`. Every strategy meets the same layouts: episode ``i`` of a cell
has seed ``--seed + i``.

An episode is the fixed shuttle PARK -> GOAL -> PARK (``legs = 2``) within ``duration`` simulated
seconds (default 10 s; unobstructed the two legs take about 2.2 s with the dwell). It is a
*success* when both legs reach their goal and pymunk reports no contact. Per strategy and cell:
success rate, contacts (touches, and episodes with one), time to goal (mean over completed legs),
path length (mean executed joint-space length of the successful episodes, rad), minimum clearance
(smallest over the episodes, and the median of the episodes' minima), strip breaks, fallbacks,
holds, and the control tick's wall time p50/p99. For the replanning baselines (which plan only
every ``control_interval`` s, see :mod:`sim.strategies`) the tick time is that of the ticks that
planned, i.e. what a tick costs when it replans.

Episodes run on an :class:`concurrent.futures.Executor` (a process pool by default; any executor
with ``submit`` works, see :func:`run_campaign`); the episode code does not know about it. Results
are identical for the same seeds whatever the executor, except the wall-clock keys: every key
named ``wall*`` or ``tick_ms*`` (see :func:`strip_wall`). Caveat: ``replan-ompl`` plans under a
time limit, so a plan that needs about that long may succeed or not depending on the machine's
load.

Writes ``<out-dir>/bench-campaign.md``, ``.json`` and plots (``bench-campaign-success.png``,
``bench-campaign-ticks.png``; matplotlib, imported only then) and prints the tables and the
targets (see :func:`check_targets`).

Example::

    python -m sim.bench --quick
    python -m sim.bench --episodes 4 --strategies elastic,open-loop --workers 2
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from elastic.errors import InputError
from sim.episode import EpisodeConfig, make_world, run_episode
from sim.scenarios import MODES
from sim.strategies import STRATEGIES, available, control_interval, make_factory

DEFAULT_COUNTS: tuple[int, ...] = (2, 4, 6, 8)
DEFAULT_SPEEDS: tuple[float, ...] = (0.5, 1.0, 2.0, 3.0)
DEFAULT_MODES: tuple[str, ...] = ("moving", "crossing", "mixed")
QUICK_COUNTS: tuple[int, ...] = (2, 6)
QUICK_SPEEDS: tuple[float, ...] = (1.0, 2.0)
QUICK_MODES: tuple[str, ...] = ("moving", "crossing")
LEGS = 2
DURATION = 10.0  # simulated s per episode
OURS = "elastic"
CONTACT_FREE_SPEED = 2.0  # target: no contact for elastic at speeds up to this ...
CONTACT_FREE_COUNT = 6  # ... with up to this many obstacles
TICK_RATIO = 10.0  # target: elastic tick p99 <= replan-ompl tick p99 / TICK_RATIO
EXECUTORS = ("process", "serial")
# Relative wall cost of an episode, to start the long ones first (results do not depend on it).
_COST = {"replan-ompl": 20.0, "replan-global": 3.0, "open-loop": 0.3}


# ----------------------------------------------------------------------------- jobs and workers
@dataclass(frozen=True)
class Job:
    """One episode of the campaign: ``index`` orders the results, whatever order they finish in."""

    index: int
    strategy: str
    config: EpisodeConfig


def episode_configs(
    modes: Sequence[str],
    counts: Sequence[int],
    speeds: Sequence[float],
    episodes: int,
    seed: int,
    base: EpisodeConfig,
) -> list[EpisodeConfig]:
    """The grid's episodes: mode x count x speed x ``episodes`` seeds ``seed, seed + 1, ...``."""
    return [
        replace(base, mode=m, n_obstacles=int(n), speed=float(v), seed=seed + i)
        for m in modes
        for n in counts
        for v in speeds
        for i in range(episodes)
    ]


def feasible(configs: Sequence[EpisodeConfig]) -> tuple[list[EpisodeConfig], dict[str, str]]:
    """The configs whose world can be built, and why the others cannot (by cell label).

    Layouts are rejection-sampled (:mod:`sim.scenarios`): e.g. 8 ``crossing`` obstacles may not
    fit. Building a world takes milliseconds, so this runs before any episode is submitted.
    """
    ok, bad = [], {}
    for c in configs:
        try:
            make_world(c)
        except InputError as exc:
            bad[f"{c.mode} n={c.n_obstacles} v={c.speed:g} seed={c.seed}"] = str(exc)
            continue
        ok.append(c)
    return ok, bad


_CONFIG = re.compile(r"\[[^\]]*\]")
_DECIMAL = re.compile(r"-?\d+\.\d+(?:e[-+]?\d+)?")


def reason_class(reason: str) -> str:
    """``reason`` with its configurations and decimal numbers elided, so reasons can be counted:
    ``"goal configuration [2.35, 1.57] is in collision: clearance -0.4 <= margin 0.0"`` becomes
    ``"goal configuration [...] is in collision: clearance x <= margin x"``."""
    return _DECIMAL.sub("x", _CONFIG.sub("[...]", reason))


class _Probe:
    """Wraps a controller: counts its modes, event kinds and break reasons, keeps its plan times."""

    def __init__(self, inner: Any, log: dict[str, Any]) -> None:
        self._inner = inner
        self._log = log

    def step(self, q_now: Any, scene: Any, dt: float) -> Any:
        cmd = self._inner.step(q_now, scene, dt)
        self._log["modes"].append(str(getattr(cmd, "mode", "?")))
        for e in cmd.events:
            self._log["events"][e.kind] += 1
            if e.kind in ("strip_broken", "fallback_failed") and e.reason:
                self._log["reasons"][f"{e.kind}: {reason_class(e.reason)}"] += 1
        return cmd

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def run_job(job: Job) -> dict[str, Any]:
    """Run one episode; a picklable summary (wall-clock keys: ``wall_seconds``, ``tick_ms*``).

    Runs in a worker process; it needs nothing but ``job``.
    """
    inner = make_factory(job.strategy)
    log: dict[str, Any] = {"modes": [], "events": Counter(), "reasons": Counter()}
    controllers: list[Any] = []

    def factory(arm: Any, goal: Any, config: EpisodeConfig) -> Any:
        ctrl = inner(arm, goal, config)
        controllers.append(ctrl)
        return _Probe(ctrl, log)

    cfg = job.config
    res = run_episode(replace(cfg, strategy=job.strategy), controller_factory=factory)
    modes: list[str] = log["modes"]
    contact_modes = [
        modes[min(len(modes) - 1, max(0, math.ceil(c.time / cfg.dt - 1e-9) - 1))]
        for c in res.contact_events
    ]
    plan_ms = [x for c in controllers for x in getattr(c, "plan_ms", [])]
    tick_ms = plan_ms if control_interval(job.strategy) is not None else res.tick_ms.tolist()
    success = res.goals_reached >= LEGS and res.contacts == 0 and not res.interrupted
    return {
        "index": job.index,
        "strategy": job.strategy,
        "mode": cfg.mode,
        "n_obstacles": cfg.n_obstacles,
        "speed": cfg.speed,
        "seed": cfg.seed,
        "success": bool(success),
        "goals_reached": res.goals_reached,
        "contacts": res.contacts,
        "first_contact": None
        if not res.contact_events
        else {
            "time": round(res.contact_events[0].time, 6),
            "link": res.contact_events[0].link,
            "obstacle": res.contact_events[0].obstacle,
            "controller_mode": contact_modes[0],
        },
        "contact_modes": dict(Counter(contact_modes)),
        "time_to_goal": [round(t, 9) for t in res.time_to_goal],
        "path_length": res.path_length,
        "min_clearance": res.min_clearance if math.isfinite(res.min_clearance) else None,
        "sim_seconds": res.sim_seconds,
        "ticks": res.ticks,
        "strip_breaks": res.strip_breaks,
        "fallbacks": res.fallbacks,
        "fallback_failures": res.fallback_failures,
        "evasions": res.evasions,
        "holds": res.holds,
        "mode_ticks": dict(sorted(Counter(modes).items())),
        "events": dict(sorted(log["events"].items())),
        "reasons": dict(sorted(log["reasons"].items())),
        "tick_ms": tick_ms,
        "tick_ms_all": res.tick_ms.tolist(),
        "wall_seconds": res.wall_seconds,
    }


class SerialExecutor(Executor):
    """An :class:`~concurrent.futures.Executor` that runs each call in ``submit`` (for tests and
    debugging: no processes, tracebacks point at the episode)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # handed to the caller through the future
            fut.set_exception(exc)
        return fut


def make_executor(kind: str, workers: int | None = None) -> Executor:
    """``"process"``: a :class:`ProcessPoolExecutor` (``workers`` processes, default the CPU
    count); ``"serial"``: :class:`SerialExecutor`."""
    if kind == "serial":
        return SerialExecutor()
    if kind == "process":
        return ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1)
    raise InputError(f"executor must be one of {', '.join(EXECUTORS)}, got {kind!r}")


class CampaignProgress:
    """``[#####     ]  52/100 episodes  elapsed 1m03s  eta 58s  failed 3`` on a stream."""

    def __init__(self, total: int, stream: TextIO | None = None, width: int = 30) -> None:
        self.total = max(1, total)
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.start = time.monotonic()
        self.done = 0
        self.failed = 0

    def __call__(self, record: dict[str, Any]) -> None:
        self.done += 1
        self.failed += not record["success"]
        frac = self.done / self.total
        elapsed = time.monotonic() - self.start
        eta = elapsed * (1 - frac) / frac if frac > 0 else math.nan
        bar = "#" * round(frac * self.width)
        line = (
            f"\r[{bar:<{self.width}}] {self.done:>4}/{self.total} episodes  elapsed "
            f"{_duration(elapsed)}  eta {_duration(eta)}  failed {self.failed}  "
            f"(last: {record['strategy']} {record['mode']} n={record['n_obstacles']} "
            f"v={record['speed']:g} seed={record['seed']})"
        )
        self.stream.write(line[: 150 + 1].ljust(120))
        if self.done >= self.total:
            self.stream.write("\n")
        self.stream.flush()


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    m, sec = divmod(round(s), 60)
    return f"{m}m{sec:02d}s" if m else f"{sec}s"


def run_campaign(
    jobs: Sequence[Job],
    executor: Executor,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run ``jobs`` on ``executor`` (longest first); the records in job order."""
    order = sorted(
        jobs, key=lambda j: (-_COST.get(j.strategy, 1.0) * j.config.n_obstacles, j.index)
    )
    futures = [executor.submit(run_job, job) for job in order]
    records: dict[int, dict[str, Any]] = {}
    try:
        for fut in as_completed(futures):
            rec = fut.result()
            records[rec["index"]] = rec
            if progress is not None:
                progress(rec)
    except BaseException:
        for fut in futures:  # do not run the rest of the campaign before reporting the error
            fut.cancel()
        raise
    return [records[j.index] for j in jobs]


# ----------------------------------------------------------------------------- aggregation
def _pct(values: Sequence[float], p: float) -> float | None:
    return float(np.percentile(values, p)) if len(values) else None


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def aggregate(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Metrics of a group of episodes (one strategy, one cell or all cells)."""
    n = len(records)
    ok = [r for r in records if r["success"]]
    mins = [r["min_clearance"] for r in records if r["min_clearance"] is not None]
    ticks = [x for r in records for x in r["tick_ms"]]
    ticks_all = [x for r in records for x in r["tick_ms_all"]]
    return {
        "episodes": n,
        "successes": len(ok),
        "success_rate": len(ok) / n if n else None,
        "contacts": int(sum(r["contacts"] for r in records)),
        "contact_episodes": sum(1 for r in records if r["contacts"]),
        "goals_reached": int(sum(r["goals_reached"] for r in records)),
        "time_to_goal": _mean([t for r in records for t in r["time_to_goal"]]),
        "path_length": _mean([r["path_length"] for r in ok]),
        "min_clearance": min(mins) if mins else None,
        "median_min_clearance": float(np.median(mins)) if mins else None,
        "strip_breaks": int(sum(r["strip_breaks"] for r in records)),
        "fallbacks": int(sum(r["fallbacks"] for r in records)),
        "fallback_failures": int(sum(r["fallback_failures"] for r in records)),
        "holds": int(sum(r["holds"] for r in records)),
        "tick_ms_p50": _pct(ticks, 50),
        "tick_ms_p99": _pct(ticks, 99),
        "tick_ms_all_p50": _pct(ticks_all, 50),
        "tick_ms_all_p99": _pct(ticks_all, 99),
    }


def _cell(r: dict[str, Any]) -> tuple[str, int, float]:
    return (r["mode"], r["n_obstacles"], r["speed"])


def summarise(records: Sequence[dict[str, Any]], strategies: Sequence[str]) -> dict[str, Any]:
    """``{"strategies": name -> metrics over all cells, "rows": per (strategy, cell) metrics}``."""
    by_strategy = {s: [r for r in records if r["strategy"] == s] for s in strategies}
    cells = sorted({_cell(r) for r in records}, key=lambda c: (MODES.index(c[0]), c[1], c[2]))
    rows = []
    for s in strategies:
        for c in cells:
            group = [r for r in by_strategy[s] if _cell(r) == c]
            if group:
                row = {"strategy": s, "mode": c[0], "n_obstacles": c[1], "speed": c[2]}
                rows.append(row | aggregate(group))
    return {"strategies": {s: aggregate(by_strategy[s]) for s in strategies}, "rows": rows}


def check_targets(summary: dict[str, Any], records: Sequence[dict[str, Any]]) -> list[dict]:
    """The issue's targets, each ``{"name", "holds" (bool or None when not measurable), "detail",
    "misses": [...]}``.

    1. ``elastic`` has the highest success rate of all strategies at every cell where any
       strategy succeeds (ties allowed).
    2. ``elastic`` has zero contacts at speeds <= 2 with <= 6 obstacles.
    3. (wall clock; in ``wall_targets``) ``elastic`` tick p99 <= replan-ompl tick p99 / 10.
    """
    out: list[dict] = []
    rows = summary["rows"]
    ours = {(r["mode"], r["n_obstacles"], r["speed"]): r for r in rows if r["strategy"] == OURS}
    if not ours:
        return [{"name": "elastic best and contact-free", "holds": None, "detail": "not run"}]
    misses = []
    for c, row in ours.items():
        others = [r for r in rows if r["strategy"] != OURS and _cell(r) == c]
        best = max(others, key=lambda r: r["success_rate"], default=None)
        if best is not None and best["success_rate"] > row["success_rate"]:
            misses.append(
                {
                    "mode": c[0],
                    "n_obstacles": c[1],
                    "speed": c[2],
                    "elastic": row["success_rate"],
                    "best": best["strategy"],
                    "best_rate": best["success_rate"],
                    "deficit": best["success_rate"] - row["success_rate"],
                }
            )
    compared = sum(1 for c in ours if any(r["strategy"] != OURS and _cell(r) == c for r in rows))
    out.append(
        {
            "name": "elastic has the highest success rate at every difficulty",
            "holds": (not misses) if compared else None,
            "detail": f"{len(ours) - len(misses)} of {len(ours)} cells"
            if compared
            else "no other strategy ran",
            "misses": misses,
        }
    )
    bad = [
        r
        for r in records
        if r["strategy"] == OURS
        and r["contacts"]
        and r["speed"] <= CONTACT_FREE_SPEED
        and r["n_obstacles"] <= CONTACT_FREE_COUNT
    ]
    covered = [
        r
        for r in records
        if r["strategy"] == OURS
        and r["speed"] <= CONTACT_FREE_SPEED
        and r["n_obstacles"] <= CONTACT_FREE_COUNT
    ]
    out.append(
        {
            "name": f"elastic: zero contacts at speed <= {CONTACT_FREE_SPEED:g} with <= "
            f"{CONTACT_FREE_COUNT} obstacles",
            "holds": (not bad) if covered else None,
            "detail": f"{len(bad)} of {len(covered)} episodes with contacts "
            f"({sum(r['contacts'] for r in bad)} touches)",
            "misses": [_episode_ref(r) for r in bad],
        }
    )
    return out


def wall_targets(summary: dict[str, Any]) -> list[dict]:
    """Target 3 of :func:`check_targets` (depends on the wall clock)."""
    s = summary["strategies"]
    ours, ompl = s.get(OURS), s.get("replan-ompl")
    name = f"elastic tick p99 <= replan-ompl tick p99 / {TICK_RATIO:g}"
    if not ours or not ompl or ours["tick_ms_p99"] is None or ompl["tick_ms_p99"] is None:
        return [{"name": name, "holds": None, "detail": "replan-ompl or elastic not run"}]
    ratio = ompl["tick_ms_p99"] / ours["tick_ms_p99"]
    return [
        {
            "name": name,
            "holds": ratio >= TICK_RATIO,
            "detail": f"elastic p99 {ours['tick_ms_p99']:.2f} ms, replan-ompl p99 "
            f"{ompl['tick_ms_p99']:.2f} ms: ratio {ratio:.1f}",
            "ratio": ratio,
        }
    ]


def _episode_ref(r: dict[str, Any]) -> dict[str, Any]:
    return {
        "mode": r["mode"],
        "n_obstacles": r["n_obstacles"],
        "speed": r["speed"],
        "seed": r["seed"],
        "contacts": r["contacts"],
        "goals_reached": r["goals_reached"],
        "first_contact": r["first_contact"],
    }


def reproduce(r: dict[str, Any], duration: float) -> str:
    """The ``sim.dynamic`` command line that replays the ``elastic`` episode of record ``r``."""
    return (
        f"python -m sim.dynamic --obstacles {r['mode']} --n {r['n_obstacles']} "
        f"--speed {r['speed']:g} --seed {r['seed']} --legs {LEGS} --duration {duration:g}"
    )


def failure_analysis(records: Sequence[dict[str, Any]], strategy: str = OURS) -> dict[str, Any]:
    """What ended ``strategy``'s failed episodes: contacts by controller mode, timeouts, reasons."""
    failed = [r for r in records if r["strategy"] == strategy and not r["success"]]
    contact_modes: Counter = Counter()
    reasons: Counter = Counter()
    for r in failed:
        contact_modes.update(r["contact_modes"])
    for r in records:
        if r["strategy"] == strategy:
            reasons.update(r["reasons"])
    return {
        "failed": len(failed),
        "with_contact": sum(1 for r in failed if r["contacts"]),
        "timeouts": sum(1 for r in failed if not r["contacts"]),
        "contacts_by_mode": dict(contact_modes.most_common()),
        "break_reasons": dict(reasons.most_common()),
    }


def strip_wall(obj: Any) -> Any:
    """``obj`` without its wall-clock keys (``wall*``, ``tick_ms*``), recursively."""
    if isinstance(obj, dict):
        return {
            k: strip_wall(v)
            for k, v in obj.items()
            if not (k.startswith("wall") or k.startswith("tick_ms"))
        }
    if isinstance(obj, list):
        return [strip_wall(v) for v in obj]
    return obj


# ----------------------------------------------------------------------------- report
def _f(v: float | None, fmt: str = ".2f") -> str:
    return "-" if v is None else format(v, fmt)


def _pc(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.0f}%"


def strategy_table(summary: dict[str, Any]) -> list[str]:
    """Markdown table of the per-strategy metrics over all cells."""
    head = (
        "| strategy | episodes | success | contacts (episodes) | time to goal s | path rad | "
        "min clear (median) | breaks | fallbacks (failed) | holds | tick ms p50 | tick ms p99 |"
    )
    lines = [head, "|" + "---|" * 12]
    for name, m in summary["strategies"].items():
        lines.append(
            f"| {name} | {m['episodes']} | {_pc(m['success_rate'])} | {m['contacts']} "
            f"({m['contact_episodes']}) | {_f(m['time_to_goal'])} | {_f(m['path_length'])} | "
            f"{_f(m['min_clearance'])} ({_f(m['median_min_clearance'])}) | {m['strip_breaks']} | "
            f"{m['fallbacks']} ({m['fallback_failures']}) | {m['holds']} | "
            f"{_f(m['tick_ms_p50'], '.3f')} | {_f(m['tick_ms_p99'], '.3f')} |"
        )
    return lines


def cell_table(summary: dict[str, Any]) -> list[str]:
    """Markdown table: success rate (contact episodes) per cell and strategy."""
    names = list(summary["strategies"])
    cells: dict[tuple, dict[str, dict]] = {}
    for r in summary["rows"]:
        cells.setdefault(_cell(r), {})[r["strategy"]] = r
    lines = [
        "| mode | n | speed | " + " | ".join(names) + " |",
        "|" + "---|" * (3 + len(names)),
    ]
    for c, by in cells.items():
        best = max((r["success_rate"] for r in by.values()), default=0.0)
        vals = []
        for s in names:
            r = by.get(s)
            if r is None:
                vals.append("-")
                continue
            text = f"{_pc(r['success_rate'])} ({r['contact_episodes']})"
            vals.append(f"**{text}**" if best > 0 and r["success_rate"] == best else text)
        lines.append(f"| {c[0]} | {c[1]} | {c[2]:g} | " + " | ".join(vals) + " |")
    return lines


def target_lines(targets: Iterable[dict]) -> list[str]:
    """One line per target, with its misses."""
    lines = []
    for t in targets:
        mark = {True: "MET", False: "MISSED", None: "n/a"}[t["holds"]]
        lines.append(f"- [{mark}] {t['name']}: {t['detail']}")
        for m in t.get("misses", [])[:12]:
            if "deficit" in m:
                lines.append(
                    f"    - {m['mode']} n={m['n_obstacles']} v={m['speed']:g}: elastic "
                    f"{_pc(m['elastic'])} < {m['best']} {_pc(m['best_rate'])}"
                )
            else:
                fc = m["first_contact"] or {}
                lines.append(
                    f"    - {m['mode']} n={m['n_obstacles']} v={m['speed']:g} seed={m['seed']}: "
                    f"{m['contacts']} contacts, first at t={fc.get('time', math.nan):.2f} s "
                    f"(link {fc.get('link')}, obstacle {fc.get('obstacle')}, controller "
                    f"{fc.get('controller_mode')}), goals {m['goals_reached']}/{LEGS}"
                )
        if len(t.get("misses", [])) > 12:
            lines.append(f"    - ... {len(t['misses']) - 12} more in the JSON")
    return lines


def provenance() -> dict[str, Any]:
    """Machine, Python, packages, date and git commit (wall-clock section of the JSON)."""
    out: dict[str, Any] = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "numpy": np.__version__,
    }
    try:
        root = Path(__file__).resolve().parent.parent
        out["commit"] = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "sim", "elastic", "bezier"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.split("\n")
        out["uncommitted"] = sorted(line[3:] for line in dirty if line.strip())
    except (OSError, subprocess.SubprocessError):
        out["commit"] = None
    return out


def build_report(
    records: list[dict[str, Any]],
    strategies: Sequence[str],
    meta: dict[str, Any],
    wall_seconds: float,
) -> dict[str, Any]:
    """The JSON document (see the module docstring for what is deterministic)."""
    summary = summarise(records, strategies)
    targets = check_targets(summary, records)
    failures = {s: failure_analysis(records, s) for s in strategies}
    episodes = [
        {k: v for k, v in r.items() if k not in ("tick_ms", "tick_ms_all")} for r in records
    ]
    return {
        "meta": meta,
        "strategies": summary["strategies"],
        "rows": summary["rows"],
        "targets": targets,
        "failures": failures,
        "episodes": episodes,
        "wall_targets": wall_targets(summary),
        "wall_clock": {"seconds": wall_seconds, **provenance()},
    }


def markdown(report: dict[str, Any]) -> str:
    """``bench-campaign.md``."""
    meta = report["meta"]
    lines = [
        "# Campaign benchmark (`python -m sim.bench`)",
        "",
        f"Grid: modes {', '.join(meta['modes'])}; obstacles {meta['counts']}; speeds "
        f"{meta['speeds']} units/s; {meta['episodes']} episodes per cell (seeds {meta['seed']}.."
        f"{meta['seed'] + meta['episodes'] - 1}). Episode: {LEGS} legs PARK -> GOAL -> PARK within "
        f"{meta['duration']:g} s at {meta['rate']:g} Hz; success = both goals reached and no "
        "contact (pymunk). Replanning baselines plan every "
        + ", ".join(f"{k} {v * 1e3:g} ms" for k, v in meta["control_intervals"].items())
        + " (their tick times are the planning ticks).",
        "",
        f"Wall time {report['wall_clock']['seconds']:.0f} s, {meta['workers']} worker(s) "
        f"({meta['executor']}), commit {report['wall_clock'].get('commit')}"
        + (
            f" + uncommitted {', '.join(report['wall_clock']['uncommitted'])}"
            if report["wall_clock"].get("uncommitted")
            else ""
        )
        + ".",
    ]
    if meta["infeasible"]:
        lines += [
            "",
            "Not run (no layout could be generated): "
            + ", ".join(meta["infeasible"])
            + f" ({next(iter(meta['infeasible'].values()))})",
        ]
    if meta["skipped"]:
        lines += ["", "Skipped: " + "; ".join(f"{k} ({v})" for k, v in meta["skipped"].items())]
    lines += ["", "## Per strategy (all cells)", "", *strategy_table(report)]
    lines += [
        "",
        "## Success rate per cell (episodes with a contact); best in bold",
        "",
        *cell_table(report),
    ]
    lines += ["", "## Targets", "", *target_lines(report["targets"] + report["wall_targets"])]
    lines += ["", "## What ended the failed episodes", ""]
    for s, f in report["failures"].items():
        lines.append(
            f"- {s}: {f['failed']} failed ({f['with_contact']} with contact, {f['timeouts']} "
            f"timed out); contacts by controller mode {f['contacts_by_mode']}; breaks "
            f"{f['break_reasons']}"
        )
    bad = [r for r in report["episodes"] if r["strategy"] == OURS and not r["success"]]
    if bad:
        lines += ["", f"## Failed `{OURS}` episodes (replay with sim.dynamic)", ""]
        for r in bad[:40]:
            why = f"{r['contacts']} contacts" if r["contacts"] else "timeout"
            lines.append(
                f"- `{reproduce(r, meta['duration'])}`: {why}, goals {r['goals_reached']}/{LEGS},"
                f" min clearance {_f(r['min_clearance'])}, holds {r['holds']}, breaks "
                f"{r['strip_breaks']}, fallbacks {r['fallbacks']}"
            )
        if len(bad) > 40:
            lines.append(f"- ... {len(bad) - 40} more in the JSON")
    if report.get("plots"):
        lines += ["", "## Plots", ""] + [
            f"![{Path(p).stem}]({Path(p).name})" for p in report["plots"]
        ]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- CLI
def _csv(kind: Callable[[str], Any]) -> Callable[[str], tuple]:
    def parse(text: str) -> tuple:
        try:
            return tuple(kind(x) for x in text.split(",") if x.strip())
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from exc

    return parse


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    p = argparse.ArgumentParser(prog="python -m sim.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=3, help="episodes per cell (default 3)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode of every cell")
    p.add_argument(
        "--strategies",
        type=_csv(str),
        default=STRATEGIES,
        help=f"comma-separated, from {','.join(STRATEGIES)} (default all)",
    )
    p.add_argument("--quick", action="store_true", help="a small grid for a first look")
    p.add_argument("--modes", type=_csv(str), default=None, help="obstacle modes (csv)")
    p.add_argument("--counts", type=_csv(int), default=None, help="obstacle counts (csv)")
    p.add_argument("--speeds", type=_csv(float), default=None, help="obstacle speeds (csv)")
    p.add_argument("--duration", type=float, default=DURATION, help="simulated s per episode")
    p.add_argument("--json", type=Path, default=None, help="JSON path (default in --out-dir)")
    p.add_argument("--out-dir", type=Path, default=Path("logs"), help="report directory")
    p.add_argument("--executor", choices=EXECUTORS, default="process")
    p.add_argument("--workers", type=int, default=None, help="processes (default: CPU count)")
    p.add_argument("--no-plots", action="store_true", help="skip the matplotlib plots")
    return p


def main(argv: list[str] | None = None, stream: TextIO | None = None) -> int:
    """Entry point: 0 after a run (targets are reported, not enforced), 2 for bad usage."""
    out = sys.stdout if stream is None else stream
    parser = build_parser()
    args = parser.parse_args(argv)
    modes = args.modes or (QUICK_MODES if args.quick else DEFAULT_MODES)
    counts = args.counts or (QUICK_COUNTS if args.quick else DEFAULT_COUNTS)
    speeds = args.speeds or (QUICK_SPEEDS if args.quick else DEFAULT_SPEEDS)
    episodes = (
        2 if args.quick and args.episodes == parser.get_default("episodes") else args.episodes
    )
    unknown = [s for s in args.strategies if s not in STRATEGIES]
    if unknown:
        parser.error(f"unknown strategies {','.join(unknown)}; valid: {','.join(STRATEGIES)}")
    bad_modes = [m for m in modes if m not in MODES]
    if bad_modes:
        parser.error(f"unknown modes {','.join(bad_modes)}; valid: {','.join(MODES)}")
    if episodes < 1 or args.seed < 0 or (args.workers is not None and args.workers < 1):
        parser.error("--episodes and --workers must be >= 1, --seed >= 0")
    if any(n < 0 for n in counts) or any(v <= 0 for v in speeds) or args.duration <= 0:
        parser.error("--counts must be >= 0, --speeds and --duration > 0")

    skipped = {s: why for s in args.strategies if (why := available(s)) is not None}
    strategies = [s for s in args.strategies if s not in skipped]
    if not strategies:
        parser.error("no strategy can run here: " + "; ".join(skipped.values()))
    base = EpisodeConfig(duration=float(args.duration), legs=LEGS)
    try:
        configs = episode_configs(modes, counts, speeds, episodes, args.seed, base)
    except InputError as exc:
        parser.error(str(exc))
    configs, infeasible = feasible(configs)
    if not configs:
        parser.error("no episode of the grid can be built: " + "; ".join(infeasible.values()))
    jobs = [Job(i, s, c) for i, (s, c) in enumerate((s, c) for s in strategies for c in configs)]
    workers = 1 if args.executor == "serial" else (args.workers or os.cpu_count() or 1)
    meta = {
        "modes": list(modes),
        "counts": list(counts),
        "speeds": list(speeds),
        "episodes": episodes,
        "seed": args.seed,
        "duration": float(args.duration),
        "legs": LEGS,
        "rate": base.rate,
        "episode_config": asdict(base),
        "strategies": strategies,
        "skipped": skipped,
        "infeasible": infeasible,
        "control_intervals": {s: iv for s in strategies if (iv := control_interval(s)) is not None},
        "success": f"goals_reached == {LEGS} and contacts == 0",
        "wall_clock_keys": "every key starting with 'wall' or 'tick_ms'",
        "executor": args.executor,
        "workers": workers,
    }
    print(
        f"sim.bench: {len(jobs)} episodes ({len(strategies)} strategies x {len(configs)} "
        f"configs), {args.executor} executor, {workers} worker(s)",
        file=sys.stderr,
    )
    t0 = time.perf_counter()
    with make_executor(args.executor, workers) as ex:
        records = run_campaign(jobs, ex, CampaignProgress(len(jobs)))
    wall = time.perf_counter() - t0
    report = build_report(records, strategies, meta, wall)

    args.out_dir.mkdir(parents=True, exist_ok=True)
    json_path = args.json or args.out_dir / "bench-campaign.json"
    md_path = args.out_dir / "bench-campaign.md"
    if not args.no_plots:
        try:
            from sim.benchplots import plot_success, plot_ticks

            report["plots"] = [
                str(plot_success(report, args.out_dir / "bench-campaign-success.png")),
                str(plot_ticks(records, strategies, args.out_dir / "bench-campaign-ticks.png")),
            ]
        except ImportError as exc:
            print(f"plots skipped: {exc} (pip install .[bench])", file=sys.stderr)
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(report, indent=1, allow_nan=False) + "\n")
    md_path.write_text(markdown(report))

    print("## Per strategy (all cells)", file=out)
    print("\n".join(strategy_table(report)), file=out)
    print("\n## Success rate per cell (episodes with a contact)", file=out)
    print("\n".join(cell_table(report)), file=out)
    print("\n## Targets", file=out)
    print("\n".join(target_lines(report["targets"] + report["wall_targets"])), file=out)
    print(
        f"\nwrote {md_path}, {json_path}" + "".join(f", {p}" for p in report.get("plots", [])),
        file=out,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
