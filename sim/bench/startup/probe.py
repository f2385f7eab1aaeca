"""One fresh process's start-up, as JSON on its last line of output (``python -m
sim.bench.startup.probe SEED``).

The demo's first leg (``EpisodeConfig(mode="moving", seed=SEED)``, the paper's arm, the "elastic"
controller with its plans beside the loop) under the measured-latency rule of
:func:`sim.episode.run_episode`: a step that took ``c`` s of wall time is charged ``L = max(1,
ceil(c / dt))`` ticks, the arm holding for the first ``L - 1``. Reported:

- ``import_s``: importing the episode code (s of wall time);
- ``build_s``: building the first controller (wall; it compiles or loads the kernels and starts
  its workers);
- ``first_motion_s``: simulated time from the first ``step()`` to the start of the first tick
  that moves the arm (s);
- ``first_step_ms``: the wall time of the first ``step()``;
- ``loop_specialisations``: compiled-kernel specialisations added while the loop ran (a kernel
  compiled or loaded inside the control loop), by kernel.
"""

from __future__ import annotations

import json
import math
import sys
import time
from typing import Any

T0 = time.perf_counter()

from numba.core.registry import CPUDispatcher  # noqa: E402

from sim.arms import shuttle_ends  # noqa: E402
from sim.episode import EpisodeConfig, elastic_controller, make_arm, make_world  # noqa: E402

HORIZON = 1.0  # s of simulated time the probe runs at most


def specialisations() -> dict[str, int]:
    """Signatures per compiled kernel of the loaded project modules."""
    out = {}
    for name, mod in list(sys.modules.items()):
        if name.split(".")[0] in {"elastic", "bezier", "sim"}:
            for key, f in list(vars(mod).items()):
                if isinstance(f, CPUDispatcher):
                    out[f"{name}.{key}"] = len(f.signatures)
    return out


def probe(seed: int) -> dict[str, Any]:
    """The start-up of one process (module docstring)."""
    import_s = time.perf_counter() - T0
    cfg = EpisodeConfig(mode="moving", seed=seed, latency="measured")
    arm = make_arm(cfg)
    world = make_world(cfg, arm)
    _, goal = shuttle_ends(cfg.arm, arm)
    t = time.perf_counter()
    ctrl = elastic_controller(arm, goal, cfg)
    build_s = time.perf_counter() - t
    before = specialisations()
    dt, sim, first, first_ms = 1.0 / cfg.rate, 0.0, math.nan, math.nan
    try:
        while sim < HORIZON and not math.isfinite(first):
            t = time.perf_counter()
            cmd = ctrl.step(world.q, world.snapshot(), dt)
            wall = time.perf_counter() - t
            first_ms = wall * 1e3 if math.isnan(first_ms) else first_ms
            held = max(1, math.ceil(wall / dt)) - 1
            for _ in range(held):
                world.step(world.q, None)
            if float(abs(cmd.q - world.q).max()) > 0.0:
                first = sim + held * dt
            world.step(cmd.q, cmd.qdot)
            sim += (held + 1) * dt
            ctrl.catch_up()
    finally:
        ctrl.close()
    after = specialisations()
    new = {k: v - before.get(k, 0) for k, v in after.items() if v != before.get(k, 0)}
    return {
        "seed": seed, "import_s": import_s, "build_s": build_s, "first_motion_s": first,
        "first_step_ms": first_ms, "loop_specialisations": new,
    }  # fmt: skip


if __name__ == "__main__":
    print(json.dumps(probe(int(sys.argv[1]) if len(sys.argv) > 1 else 0)))
