"""Plan times of the GlobalPlanner for n-link arms beside OMPL RRT-Connect on the same queries.

A query (seeded) is 4 discs around the base (centres at 0.35-0.9 of the reach, radii 0.08-0.14
of it) and a start and goal drawn uniformly from ``[-pi, pi]^n``, both free, whose straight line
is not certified (else every planner returns it at once). Planners, each timed from the call to
the certified trajectory:

    global   GlobalPlanner(arm, res), method "auto": the grid for up to 3 links, else sampling
    rrt      GlobalPlanner(arm, res, "sampling", seed=i): our RRT-Connect (elastic.planners.rrt)
    ompl     OmplPlanner(arm, res, seed=i, time_limit): RRT-Connect with the fair check (the
             scalar closed-form clearance per state, the bubble certificate per motion,
             elastic.planners.ompl_check), set-up + solve + simplify + resample + certify_path

A failure is timed too (the median is over every query, failures at their cost).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from elastic.errors import PlanningError
from elastic.geometry.arm import PRESETS, PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.planners.certify import certify_path
from elastic.planners.global_planner import GlobalPlanner

DEFAULT_ARMS: dict[str, PlanarArm] = {
    "3link": PlanarArm((8.0, 6.0, 4.0), link_radius=0.3),
    "4link": PlanarArm((6.0, 5.0, 4.0, 3.0), link_radius=0.3),
    "5link": PlanarArm((5.0, 4.0, 4.0, 3.0, 2.0), link_radius=0.3),
}
"""The arms measured (reach 17-18, the paper arm's 17) where ``elastic.geometry.arm.PRESETS`` has
none of
that name."""

PLANNERS: tuple[str, ...] = ("global", "rrt", "ompl")


def arm_named(name: str) -> PlanarArm:
    """Issue 12's preset (``elastic.geometry.arm.PRESETS``) of that name,
    else :data:`DEFAULT_ARMS`'s."""
    return PRESETS[name] if name in PRESETS else DEFAULT_ARMS[name]


Query = tuple[Scene, np.ndarray, np.ndarray]


def queries(arm: PlanarArm, count: int, seed: int = 0) -> list[Query]:
    """``count`` seeded queries (module docstring)."""
    rng = np.random.default_rng(seed)
    reach = float(arm.lengths.sum())
    out: list[Query] = []
    while len(out) < count:
        ang = rng.uniform(0.0, 2 * np.pi, 4)
        dist = rng.uniform(0.35, 0.9, 4) * reach
        radii = rng.uniform(0.08, 0.14, 4) * reach
        scene = Scene(
            Circle(d * np.array([np.cos(a), np.sin(a)]), r)
            for a, d, r in zip(ang, dist, radii, strict=True)
        )
        q = rng.uniform(-np.pi, np.pi, (2, arm.n))
        if np.all(scene.clearance(arm, q) > 0) and not certify_path(arm, scene, q).ok:
            out.append((scene, q[0], q[1]))
    return out


def planner(name: str, arm: PlanarArm, res: float, seed: int, time_limit: float) -> Any:
    """The planner ``name`` of :data:`PLANNERS` for one query."""
    if name == "global":
        return GlobalPlanner(arm, res)
    if name == "rrt":
        return GlobalPlanner(arm, res, "sampling", seed=seed)
    from elastic.planners.ompl_planner import OmplPlanner

    return OmplPlanner(arm, res, seed=seed, time_limit=time_limit)


def run(
    arm: PlanarArm,
    count: int,
    res: float,
    names: tuple[str, ...],
    time_limit: float,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Every planner on every query: ``{name: {"times": [...], "ok": [...], "length": [...]}}``
    (times in s, lengths in rad, None for a failure)."""
    results: dict[str, Any] = {n: {"times": [], "ok": [], "length": []} for n in names}
    for i, (scene, start, goal) in enumerate(queries(arm, count)):
        for name in names:
            p = planner(name, arm, res, i, time_limit)
            t0 = time.perf_counter()
            try:
                traj = p.plan(start, goal, scene)
                ok, length = True, traj.length
            except PlanningError:
                ok, length = False, None
            results[name]["times"].append(time.perf_counter() - t0)
            results[name]["ok"].append(ok)
            results[name]["length"].append(length)
        if progress is not None:
            progress(f"{arm.n} links: query {i + 1}/{count}")
    return results
