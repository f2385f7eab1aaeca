"""``python -m sim.bench.strategies.fabrics_tune``: tune the fabrics strategy on held-out seeds.

The campaign's episodes (:func:`~sim.bench.campaign.jobs.run_job`, the same grid of modes,
counts and speeds, 2 legs within 10 s) on seeds from ``--seed`` (default 1000: the campaign's
start at 0 and use a few, so the report never meets a layout the setting was chosen on). A
coordinate sweep from fabrics' defaults (:data:`STAGES`): each stage varies one setting of
:class:`~sim.bench.strategies.fabrics_peer.FabricsParams` from the best so far and keeps the
best; *best* is the most successful episodes (both legs, no contact), then the fewest contact
episodes, then the shortest median time to goal. Prints a table per stage and writes
``<out-dir>/fabrics-tune.md`` and ``.json``; ``--resume`` takes an earlier run's JSON and runs
only the settings it lacks (e.g. after :data:`STAGES` grew). Needs the fabrics venv (exit 2
without it).

Example::

    python -m sim.bench.strategies.fabrics_tune --episodes 2 --workers 2
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np

from sim.bench.campaign.jobs import (
    DEFAULT_COUNTS,
    DEFAULT_MODES,
    DEFAULT_SPEEDS,
    DURATION,
    LEGS,
    Job,
    episode_configs,
    feasible,
    run_job,
)
from sim.bench.cli import command_line, csv_type
from sim.bench.report import machine_info, machine_line, write_json, write_text
from sim.bench.strategies.fabrics_client import unavailable
from sim.bench.strategies.fabrics_peer import FabricsParams, fabrics_factory
from sim.episode import EpisodeConfig

# The collision terms tried besides fabrics' defaults (FabricPlannerConfig: x is the distance
# |p - c| / (r_obstacle + r_body) - 1, xdot its rate; the geometry acts only when approaching).
GENTLE = (
    ("collision_geometry", "-1.0 / (x ** 2) * (-0.5 * (ca.sign(xdot) - 1)) * xdot ** 2"),
    ("collision_finsler", "0.5 / (x ** 2) * xdot ** 2"),
)
"""Weaker near contact (1/x^2 instead of 1/x^5) and felt farther away."""
STRONG = (
    ("collision_geometry", "-2.0 / (x ** 1) * (-0.5 * (ca.sign(xdot) - 1)) * xdot ** 2"),
    ("collision_finsler", "1.0 / (x ** 1) * xdot ** 2"),
)
"""1/x: acts from farther away, much weaker near contact (no 1e6 accelerations)."""
STAGES: tuple[tuple[str, tuple[Any, ...]], ...] = (
    ("goal_weight", (1.0, 2.0, 4.0, 8.0, 16.0)),
    ("body_margin", (0.4, 0.9, 1.4)),
    ("planner", ((), GENTLE, STRONG)),
)
TERM_NAMES = {(): "defaults", GENTLE: "gentle 1/x^2", STRONG: "strong 1/x"}


def _run(job: Job, params: FabricsParams) -> dict[str, Any]:
    """One episode with ``params`` (top level: picklable for the process pool)."""
    return run_job(job, factory=fabrics_factory(params))


def score(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Successes, contact episodes, timeouts, median time to goal (s, over completed legs),
    episodes with actions zeroed for being too large, compute_action p50 (ms)."""
    ttg = [t for r in records for t in r["leg_times"]]
    compute = [x for r in records for x in r["diagnostics"]["tick_ms_compute"]]
    return {
        "episodes": len(records),
        "successes": sum(r["success"] for r in records),
        "contact_episodes": sum(1 for r in records if r["contacts"]),
        "timeouts": sum(1 for r in records if not r["success"] and not r["contacts"]),
        "median_time_to_goal": float(np.median(ttg)) if ttg else None,
        "zeroed_large_episodes": sum(1 for r in records if r["diagnostics"]["zeroed_large"]),
        "clamp_ticks": sum(r["diagnostics"]["clamp_ticks"] for r in records),
        "tick_ms_compute_p50": float(np.median(compute)) if compute else None,
    }


def _key(s: dict[str, Any]) -> tuple:
    ttg = s["median_time_to_goal"]
    return (-s["successes"], s["contact_episodes"], np.inf if ttg is None else ttg)


def label(p: FabricsParams) -> str:
    """A setting in one line."""
    terms = TERM_NAMES.get(p.planner, "custom")
    return f"goal_weight {p.goal_weight:g}, body_margin {p.body_margin:g}, terms {terms}"


def evaluate(
    params: FabricsParams, configs: Sequence[EpisodeConfig], pool: ProcessPoolExecutor
) -> dict[str, Any]:
    """``params`` on every episode of ``configs``: the :func:`score` and the records."""
    jobs = [Job(i, "fabrics", c) for i, c in enumerate(configs)]
    records = list(pool.map(_run, jobs, [params] * len(jobs)))
    return {"setting": label(params), "params": asdict(params), **score(records),
            "episodes_detail": [_brief(r) for r in records]}  # fmt: skip


def _brief(r: dict[str, Any]) -> dict[str, Any]:
    d = r["diagnostics"]
    return {
        "mode": r["mode"], "count": r["count"], "speed": r["speed"], "seed": r["seed"],
        "success": r["success"], "contacts": r["contacts"], "goals_reached": r["goals_reached"],
        "zeroed_large": d["zeroed_large"], "max_action": d["max_action"],
    }  # fmt: skip


def sweep(
    configs: Sequence[EpisodeConfig],
    workers: int,
    out: Any = sys.stdout,
    known: dict[str, dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """The coordinate sweep of :data:`STAGES` from fabrics' defaults; every result and the
    chosen setting. Settings in ``known`` (results of an earlier sweep on the same episodes, by
    :func:`label`) are not run again."""
    best = FabricsParams()
    results: dict[str, dict[str, Any]] = dict(known or {})
    stages = []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for name, values in STAGES:
            rows = []
            for v in values:
                p = replace(best, **{name: v})
                if label(p) not in results:
                    t0 = time.perf_counter()
                    results[label(p)] = evaluate(p, configs, pool)
                    results[label(p)]["wall_seconds"] = time.perf_counter() - t0
                rows.append(results[label(p)])
                print(_row(rows[-1]), file=out, flush=True)
            chosen = min(rows, key=_key)
            best = FabricsParams(**_params(chosen["params"]))
            stages.append(
                {"stage": name, "rows": [r["setting"] for r in rows], "chosen": chosen["setting"]}
            )
            print(f"stage {name}: chose {chosen['setting']}", file=out, flush=True)
    return {"stages": stages, "results": results, "chosen": label(best), "params": asdict(best)}


def _params(d: dict[str, Any]) -> dict[str, Any]:
    return {**d, "planner": tuple(tuple(kv) for kv in d["planner"])}


HEAD = ("| setting | success | contact episodes | timeouts | median time to goal s | "
        "episodes with actions > 1e6 zeroed | clamp ticks | compute_action p50 ms |")  # fmt: skip


def _row(s: dict[str, Any]) -> str:
    ttg = "-" if s["median_time_to_goal"] is None else f"{s['median_time_to_goal']:.2f}"
    comp = s["tick_ms_compute_p50"]
    return (
        f"| {s['setting']} | {s['successes']}/{s['episodes']} | {s['contact_episodes']} | "
        f"{s['timeouts']} | {ttg} | {s['zeroed_large_episodes']} | {s['clamp_ticks']} | "
        f"{'-' if comp is None else f'{comp:.3f}'} |"
    )


def _markdown(doc: dict[str, Any]) -> str:
    m = doc["meta"]
    lines = [
        "# fabrics tuning (`python -m sim.bench.strategies.fabrics_tune`)",
        "",
        f"Command: `{m['command']}`. {m['episodes_total']} episodes per setting: modes "
        f"{', '.join(m['modes'])}; obstacles {m['counts']}; speeds {m['speeds']} units/s; seeds "
        f"{m['seed']}..{m['seed'] + m['episodes'] - 1}; {LEGS} legs within {m['duration']:g} s.",
        "",
        machine_line(doc["wall_clock"]),
    ]
    for st in doc["sweep"]["stages"]:
        lines += ["", f"## Stage: {st['stage']}", "", HEAD, "|" + "---|" * 8]
        lines += [_row(doc["sweep"]["results"][s]) for s in st["rows"]]
        lines += ["", f"Chosen: {st['chosen']}."]
    lines += ["", f"**Chosen setting: {doc['sweep']['chosen']}.**"]
    return "\n".join(lines) + "\n"


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    p = argparse.ArgumentParser(
        prog="python -m sim.bench.strategies.fabrics_tune",
        description=(__doc__ or "").split("\n\n")[0],
    )
    p.add_argument("--seed", type=int, default=1000, help="first seed of every cell (default 1000)")
    p.add_argument("--episodes", type=int, default=2, help="seeds per cell (default 2)")
    p.add_argument("--modes", type=csv_type(str), default=DEFAULT_MODES, help="obstacle modes")
    p.add_argument("--counts", type=csv_type(int), default=DEFAULT_COUNTS, help="obstacle counts")
    p.add_argument(
        "--speeds", type=csv_type(float), default=DEFAULT_SPEEDS, help="speeds (units/s)"
    )
    p.add_argument("--duration", type=float, default=DURATION, help="simulated s per episode")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--out-dir", type=Path, default=Path("logs"), help="report directory")
    p.add_argument(
        "--resume",
        type=Path,
        default=None,
        help="an earlier fabrics-tune.json on the same episodes: its settings are not run again",
    )
    return p


def _known(path: Path | None, meta: dict[str, Any], parser: argparse.ArgumentParser) -> dict:
    """The results of the earlier sweep at ``path`` (exits 2 if its episodes differ)."""
    if path is None:
        return {}
    try:
        doc = json.loads(path.read_text())
        same = all(doc["meta"][k] == v for k, v in meta.items() if k != "command")
        results = dict(doc["sweep"]["results"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        parser.error(f"--resume {path}: not a fabrics-tune.json ({exc})")
    if not same:
        parser.error(f"--resume {path}: its episodes are not these ({doc['meta']})")
    return results


def main(argv: list[str] | None = None) -> int:
    """Entry point: 0 after the sweep, 2 for bad usage or without the fabrics venv."""
    parser = build_parser()
    args = parser.parse_args(argv)
    why = unavailable()
    if why is not None:
        parser.error(why)
    if args.episodes < 1 or args.workers < 1 or args.seed < 0 or args.duration <= 0:
        parser.error("--episodes and --workers must be >= 1, --seed >= 0, --duration > 0")
    base = EpisodeConfig(duration=float(args.duration), legs=LEGS)
    configs, _ = feasible(
        episode_configs(args.modes, args.counts, args.speeds, args.episodes, args.seed, base)
    )
    meta = {
        "command": command_line("python -m sim.bench.strategies.fabrics_tune", argv),
        "modes": list(args.modes), "counts": list(args.counts), "speeds": list(args.speeds),
        "seed": args.seed, "episodes": args.episodes, "episodes_total": len(configs),
        "duration": args.duration,
    }  # fmt: skip
    print(f"fabrics_tune: {len(configs)} episodes per setting", file=sys.stderr)
    print(HEAD + "\n|" + "---|" * 8)
    t0 = time.perf_counter()
    known = _known(args.resume, meta, parser)
    doc = {"meta": meta, "sweep": sweep(configs, args.workers, known=known)}
    doc["wall_clock"] = {"seconds": time.perf_counter() - t0, **machine_info()}
    json_path = write_json(args.out_dir / "fabrics-tune.json", doc)
    md_path = write_text(args.out_dir / "fabrics-tune.md", _markdown(doc))
    print(f"\nchosen: {doc['sweep']['chosen']}\nwrote {md_path}, {json_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
