"""``python -m sim.bench.mppi_sweep``: tune strategy ``mppi`` on seeds the campaign does not use.

Runs the campaign's episode (:mod:`sim.bench.campaign.jobs`: PARK -> GOAL -> PARK, success = both
goals and no contact) with :class:`~sim.bench.strategies.mppi.Mppi` for variants of
:class:`~sim.bench.strategies.mppi.MppiParams`, one field at a time away from a base (``--base``),
on seeds from 1000 (the campaign's report uses seeds from 0). Prints, and writes to
``<out-dir>/mppi-sweep.md`` and ``.json``, per variant: successes with their 95 % Wilson interval,
McNemar's exact p against the base on the same episodes, contact episodes, the median time to
goal of the successes and the tick's wall time (p50, p99). The defaults of ``MppiParams`` and the
sweep that chose them are in ``docs/TUNING.md``. Exit status 0 after a run, 2 for bad usage.

Example::

    python -m sim.bench.mppi_sweep --vary samples=64,128,256 --vary temperature=0.03,0.3
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from concurrent.futures import as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from elastic.errors import ElasticError
from sim.bench.campaign.executors import EXECUTORS, make_executor
from sim.bench.campaign.jobs import LEGS, episode_configs, layout_fields
from sim.bench.campaign.progress import CampaignProgress
from sim.bench.campaign.stats import mcnemar_exact, wilson_interval
from sim.bench.cli import command_line, csv_type
from sim.bench.report import machine_info, machine_line, write_json, write_text
from sim.bench.strategies.mppi import Mppi, MppiParams
from sim.episode import EpisodeConfig, run_episode

PROG = "python -m sim.bench.mppi_sweep"
SEED = 1000  # first held-out seed: the campaign's report uses 0, 1, ...
MODES: tuple[str, ...] = ("moving", "crossing", "mixed")
COUNTS: tuple[int, ...] = (2, 6)
SPEEDS: tuple[float, ...] = (1.0, 2.0)


@dataclass(frozen=True)
class SweepJob:
    """One episode of one variant: ``overrides`` of :class:`MppiParams` over the base."""

    index: int
    label: str
    overrides: tuple[tuple[str, Any], ...]
    config: EpisodeConfig


def run_sweep_job(job: SweepJob) -> dict[str, Any]:
    """Run one episode (in any process); its record (wall-clock key: ``tick_ms``)."""
    cfg = job.config
    params = MppiParams(max_joint_speed=cfg.max_joint_speed, **dict(job.overrides))

    def factory(arm: Any, goal: Any, config: EpisodeConfig) -> Mppi:
        return Mppi(arm, goal, params, seed=int(config.seed))

    res = run_episode(cfg, controller_factory=factory)
    done = len(res.time_to_goal) >= LEGS
    return {
        "index": job.index,
        "label": job.label,
        "key": [cfg.mode, cfg.n_obstacles, cfg.speed, cfg.seed],
        "strategy": job.label,
        **layout_fields(cfg),
        "success": bool(done and res.contacts == 0),
        "contacts": res.contacts,
        "time_to_goal": float(sum(res.time_to_goal)) if done else None,
        "holds": res.holds,
        "tick_ms": res.tick_ms.tolist(),
    }


def _field_type(name: str) -> type:
    kinds = {f.name: f.type for f in dataclasses.fields(MppiParams)}
    if name not in kinds or name == "max_joint_speed":
        valid = ", ".join(k for k in kinds if k != "max_joint_speed")
        raise argparse.ArgumentTypeError(f"unknown MppiParams field {name!r}; valid: {valid}")
    return {"int": int, "float": float, "bool": bool}[str(kinds[name])]


def _value(kind: type, text: str) -> Any:
    if kind is bool:
        if text not in ("true", "false"):
            raise argparse.ArgumentTypeError(f"{text!r} is not true or false")
        return text == "true"
    return kind(text)


def _assignment(text: str) -> tuple[str, tuple[Any, ...]]:
    """``"field=v1,v2"`` -> ``(field, (v1, v2))`` typed as the field."""
    name, sep, values = text.partition("=")
    if not sep or not values:
        raise argparse.ArgumentTypeError(f"{text!r} is not field=value[,value...]")
    kind = _field_type(name.strip())
    try:
        return name.strip(), tuple(_value(kind, v.strip()) for v in values.split(",") if v.strip())
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from exc


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows every default)."""
    p = argparse.ArgumentParser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--vary", type=_assignment, action="append", default=[],
                   help="field=v1,v2,...: one variant per value (repeatable)")  # fmt: skip
    p.add_argument("--base", type=_assignment, action="append", default=[],
                   help="field=value: the base's value (repeatable; default MppiParams())",
                   )  # fmt: skip
    p.add_argument("--episodes", type=int, default=4, help="seeds per cell (default 4)")
    p.add_argument("--seed", type=int, default=SEED, help=f"first seed (default {SEED})")
    p.add_argument("--modes", type=csv_type(str), default=MODES, help="obstacle modes")
    p.add_argument("--counts", type=csv_type(int), default=COUNTS, help="obstacle counts")
    p.add_argument("--speeds", type=csv_type(float), default=SPEEDS, help="speeds (units/s)")
    p.add_argument("--duration", type=float, default=10.0, help="simulated s per episode")
    p.add_argument("--executor", choices=EXECUTORS, default="process")
    p.add_argument("--workers", type=int, default=None, help="processes (default: CPU count)")
    p.add_argument("--out-dir", type=Path, default=Path("logs"), help="report directory")
    return p


def variants(args: argparse.Namespace) -> list[tuple[str, tuple[tuple[str, Any], ...]]]:
    """``[(label, overrides)]``: the base first, then one variant per ``--vary`` value."""
    base = {name: values[-1] for name, values in args.base}
    out = [("base", tuple(base.items()))]
    for name, values in args.vary:
        for v in values:
            out.append((f"{name}={v}", tuple((base | {name: v}).items())))
    return out


def summarise(records: list[dict[str, Any]], labels: list[str]) -> list[dict[str, Any]]:
    """Per variant: successes and Wilson interval, McNemar p against the base, contacts, ticks."""
    base = {tuple(r["key"]): r["success"] for r in records if r["label"] == "base"}
    rows = []
    for label in labels:
        mine = [r for r in records if r["label"] == label]
        ok = sum(r["success"] for r in mine)
        b = sum(1 for r in mine if r["success"] and not base.get(tuple(r["key"]), True))
        c = sum(1 for r in mine if not r["success"] and base.get(tuple(r["key"]), False))
        ticks = np.concatenate([r["tick_ms"] for r in mine]) if mine else np.zeros(0)
        times = [r["time_to_goal"] for r in mine if r["success"]]
        rows.append({
            "variant": label, "episodes": len(mine), "successes": ok,
            "success_ci": list(wilson_interval(ok, len(mine))) if mine else None,
            "better_than_base": b, "worse_than_base": c, "p_vs_base": mcnemar_exact(b, c),
            "contact_episodes": sum(1 for r in mine if r["contacts"]),
            "holds": sum(r["holds"] for r in mine),
            "time_to_goal_median": float(np.median(times)) if times else None,
            "tick_ms_p50": float(np.percentile(ticks, 50)) if ticks.size else None,
            "tick_ms_p99": float(np.percentile(ticks, 99)) if ticks.size else None,
        })  # fmt: skip
    return rows


def table(rows: list[dict[str, Any]]) -> list[str]:
    """The Markdown table of :func:`summarise`'s rows."""
    lines = [
        "| variant | success [95% CI] | +/- vs base (McNemar p) | contact episodes | holds | "
        "time to goal s (median) | tick ms p50 | tick ms p99 |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lo, hi = r["success_ci"] or (0.0, 0.0)
        ttg = "-" if r["time_to_goal_median"] is None else f"{r['time_to_goal_median']:.2f}"
        lines.append(
            f"| {r['variant']} | {r['successes']}/{r['episodes']} [{100 * lo:.0f}-{100 * hi:.0f}%]"
            f" | +{r['better_than_base']}/-{r['worse_than_base']} ({r['p_vs_base']:.2f}) | "
            f"{r['contact_episodes']} | {r['holds']} | {ttg} | {r['tick_ms_p50']:.2f} | "
            f"{r['tick_ms_p99']:.2f} |"
        )
    return lines


def main(argv: list[str] | None = None, stream: TextIO | None = None) -> int:
    """Entry point: 0 after a run, 2 for bad usage."""
    out = sys.stdout if stream is None else stream
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.seed < 0 or (args.workers is not None and args.workers < 1):
        parser.error("--episodes and --workers must be >= 1, --seed >= 0")
    todo = variants(args)
    try:
        for _, overrides in todo:
            MppiParams(**dict(overrides))
        base_cfg = EpisodeConfig(duration=float(args.duration), legs=LEGS)
        configs = episode_configs(
            args.modes, args.counts, args.speeds, args.episodes, args.seed, base_cfg
        )
    except ElasticError as exc:
        parser.error(str(exc))
    jobs = [
        SweepJob(i, label, overrides, c)
        for i, ((label, overrides), c) in enumerate((v, c) for v in todo for c in configs)
    ]
    print(f"{PROG}: {len(todo)} variants x {len(configs)} episodes", file=sys.stderr)
    t0 = time.perf_counter()
    progress = CampaignProgress(len(jobs))
    with make_executor(args.executor, args.workers) as ex:
        futures = [ex.submit(run_sweep_job, j) for j in jobs]
        records = []
        for f in as_completed(futures):
            records.append(f.result())
            progress(records[-1])
    records.sort(key=lambda r: r["index"])
    wall = time.perf_counter() - t0
    rows = summarise(records, [label for label, _ in todo])
    info = {"command": command_line(PROG, argv), **machine_info()}
    head = [
        f"# MPPI sweep (`{info['command']}`)",
        "",
        f"Modes {', '.join(args.modes)}; obstacles {list(args.counts)}; speeds "
        f"{list(args.speeds)}; seeds {args.seed}..{args.seed + args.episodes - 1} per cell; base "
        f"{dict(todo[0][1]) or 'MppiParams()'}. Wall time {wall:.0f} s.",
        "",
        machine_line(info),
        "",
    ]
    text = "\n".join([*head, *table(rows)]) + "\n"
    drop = ("tick_ms", "key", "strategy")
    doc = {"variants": rows, "episodes": [{k: v for k, v in r.items() if k not in drop}
                                          for r in records],
           "base": dict(todo[0][1]), "wall_clock": {"seconds": wall, **info}}  # fmt: skip
    write_json(args.out_dir / "mppi-sweep.json", doc)
    md = write_text(args.out_dir / "mppi-sweep.md", text)
    print(text, file=out)
    print(f"wrote {md}", file=out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
