"""``python -m sim.dynamic``: the paper's arm shuttles between PARK and GOAL among moving obstacles.

Each control tick (``--dt`` s of simulated time):

1. the planner perceives ``scene = world.snapshot()`` (geometry and velocities only);
2. ``command = replanner.step(world.q, scene, dt)`` (elastic strip seeded by the Bezier planner,
   global C-space fallback when the strip breaks);
3. ``world.step(command.q, command.qdot)`` moves the arm's kinematic links and the obstacles
   (pymunk is the ground truth: every link-obstacle touch is logged as a contact);
4. the recorder logs the arm, obstacles, strip, forces, metrics and events to Rerun.

When a goal is reached and the arm has rested ``--dwell`` s, a new leg starts toward the other
end (``--legs`` legs, 0 = until ``--duration``). ``tick_ms`` is the wall time of step 2 alone.
By default the run is saved to ``logs/dynamic.rrd``; see ``--spawn``, ``--connect``, ``--serve``.

Example::

    python -m sim.dynamic --obstacles moving --n 6 --speed 2 --duration 20
    rerun logs/dynamic.rrd
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np

from bezier.planner import BezierPlanner
from elastic.arm import PlanarArm
from elastic.cspace import GlobalPlanner
from elastic.errors import ElasticError
from elastic.replanner import Replanner
from sim.record import Recorder
from sim.scenarios import GOAL, MODES, PARK
from sim.world import World

PLANNERS = ("bezier", "global")


@dataclass
class Summary:
    """What a run did (times in s, clearances in length units)."""

    ticks: int = 0
    sim_time: float = 0.0
    wall_time: float = 0.0
    goals_reached: int = 0
    breaks: int = 0
    fallbacks: int = 0
    fallback_failures: int = 0
    evasions: int = 0
    holds: int = 0
    contacts: int = 0
    min_clearance: float = math.inf
    tick_ms: list[float] = field(default_factory=list)
    interrupted: bool = False

    def lines(self) -> list[str]:
        ms = np.array(self.tick_ms) if self.tick_ms else np.zeros(1)
        return [
            f"ticks {self.ticks} ({self.sim_time:.2f} s simulated, {self.wall_time:.2f} s wall)"
            + (" - interrupted" if self.interrupted else ""),
            f"goals reached {self.goals_reached}; strip breaks {self.breaks}, fallbacks "
            f"{self.fallbacks} (failed {self.fallback_failures}), evasions {self.evasions}, "
            f"holds {self.holds}",
            f"contacts (pymunk, link-obstacle) {self.contacts}; min clearance "
            f"{self.min_clearance:.3f}",
            f"replanner tick ms: median {np.median(ms):.3f}, p99 {np.percentile(ms, 99):.3f}, "
            f"max {ms.max():.3f}",
        ]


def build_parser() -> argparse.ArgumentParser:
    """The command line (the recording options come from :meth:`Recorder.add_args`)."""
    p = argparse.ArgumentParser(prog="python -m sim.dynamic", description=__doc__.split("\n\n")[0])
    p.add_argument("--obstacles", choices=MODES, default="moving", help="obstacle mode")
    p.add_argument("--n", type=int, default=4, help="number of obstacles")
    p.add_argument("--speed", type=float, default=1.5, help="obstacle speed (units/s)")
    p.add_argument("--polygons", type=float, default=0.5, help="fraction of polygon obstacles")
    p.add_argument("--seed", type=int, default=0, help="seed of the obstacle layout")
    p.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    p.add_argument("--dt", type=float, default=0.01, help="control period (s)")
    p.add_argument("--max-joint-speed", type=float, default=1.0, help="rad/s")
    p.add_argument("--link-radius", type=float, default=0.1, help="link half-width (units)")
    p.add_argument("--resolution", type=float, default=5.0, help="planner resolution (deg)")
    p.add_argument("--planner", choices=PLANNERS, default="bezier", help="initial planner")
    p.add_argument("--fallback", choices=(*PLANNERS, "none"), default="global")
    p.add_argument("--legs", type=int, default=0, help="legs to run (0: until --duration)")
    p.add_argument("--dwell", type=float, default=0.5, help="rest at a goal before turning (s)")
    p.add_argument("--realtime", action="store_true", help="pace the loop to the wall clock")
    Recorder.add_args(p)
    return p


def _planner(name: str, arm: PlanarArm, resolution: float) -> Any:
    if name == "bezier":
        return BezierPlanner(arm, resolution_deg=resolution)
    return GlobalPlanner(arm, resolution_deg=resolution)


def _count(summary: Summary, rp: Replanner) -> None:
    summary.breaks += rp.breaks
    summary.fallbacks += rp.fallbacks
    summary.fallback_failures += rp.fallback_failures
    summary.evasions += rp.evasions
    summary.holds += rp.holds


def run(args: argparse.Namespace, recorder: Recorder | None = None) -> Summary:
    """Run the loop described in the module docstring; returns its :class:`Summary`.

    ``recorder`` defaults to one built from ``args`` (and is closed here in that case).
    """
    arm = PlanarArm((10.0, 7.0), link_radius=args.link_radius)
    world = World(
        arm,
        mode=args.obstacles,
        n_obstacles=args.n,
        speed=args.speed,
        seed=args.seed,
        dt=args.dt,
        polygons=args.polygons,
    )
    planner = _planner(args.planner, arm, args.resolution)
    fallback = None if args.fallback == "none" else _planner(args.fallback, arm, args.resolution)
    ends = (np.array(GOAL), np.array(PARK))

    def replanner(leg: int) -> Replanner:
        return Replanner(arm, ends[leg % 2], planner, fallback, args.max_joint_speed)

    own = recorder is None
    rec = Recorder.from_args(args, arm, world, name="dynamic") if recorder is None else recorder
    summary = Summary()
    leg, rp, rested = 0, replanner(0), 0.0
    n_ticks = round(args.duration / args.dt)
    start = time.perf_counter()
    scene = world.snapshot()
    try:
        for k in range(n_ticks):
            t0 = time.perf_counter()
            cmd = rp.step(world.q, scene, args.dt)
            summary.tick_ms.append(1e3 * (time.perf_counter() - t0))
            world.step(cmd.q, cmd.qdot)
            scene = world.snapshot()
            clear = float(scene.clearance(arm, world.q))
            summary.min_clearance = min(summary.min_clearance, clear)
            events: list[Any] = list(cmd.events)
            summary.goals_reached += sum(e.kind == "goal_reached" for e in cmd.events)
            rested = rested + args.dt if rp.done else 0.0
            if rp.done and rested >= args.dwell and (args.legs == 0 or leg + 1 < args.legs):
                _count(summary, rp)
                leg, rp, rested = leg + 1, replanner(leg + 1), 0.0
                to = "GOAL" if leg % 2 == 0 else "PARK"
                events.append(SimpleNamespace(kind="leg", message=f"leg {leg}: toward {to}"))
            rec.log_tick(
                k,
                world.time,
                world.q,
                strip=rp.strip,
                events=events,
                metrics={"min_clearance": clear, "tick_ms": summary.tick_ms[-1]},
            )
            summary.ticks = k + 1
            if args.legs and leg + 1 >= args.legs and rp.done and rested >= args.dwell:
                break
            if args.realtime:
                lag = world.time - (time.perf_counter() - start)
                if lag > 0:
                    time.sleep(lag)
    except KeyboardInterrupt:
        summary.interrupted = True
    finally:
        _count(summary, rp)
        summary.sim_time = world.time
        summary.wall_time = time.perf_counter() - start
        summary.contacts = len(world.contacts)
        if own:
            rec.close()
    return summary


def main(argv: list[str] | None = None) -> int:
    """Entry point: parse, run, print the summary; 2 on bad input, 130 after Ctrl-C."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.dt <= 0 or args.duration <= 0:
        parser.error("--dt and --duration must be > 0")
    try:
        summary = run(args)
    except ElasticError as exc:
        print(f"error: {exc}")
        return 2
    for line in summary.lines():
        print(line)
    return 130 if summary.interrupted else 0


if __name__ == "__main__":
    raise SystemExit(main())
