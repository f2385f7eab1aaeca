"""TEST DOUBLE of the fabrics worker: the real serve loop and wire format, a planner that is NOT
fabrics.

``python -I tests/fabrics_double.py`` runs :func:`sim.bench.strategies.fabrics_worker.serve` (the
worker's own loop, imported from its file as the worker imports itself) with
:class:`DoublePlanner`: a joint-space PD attractor ``qddot = k (goal - q) - c qdot`` that ignores
the obstacles. It tests the protocol, the controller and the error paths without the fabrics
venv; it says nothing about fabrics' behaviour. The environment variable :data:`SCRIPT_VAR`
(JSON) scripts misbehaviour at given ticks (0-based): ``crash_at`` (exit 3 without a word),
``hang_at`` (sleep), ``raise_at`` (an exception, reported as an error), ``zero_at`` with
``zero_magnitude`` (an action of exactly zero, as fabrics returns above 1e6), ``nan_at``,
``fail_build``, ``print_at_build`` (text on standard output, as fabrics prints while it builds),
and ``gain`` (k; c = 2 sqrt(k)).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

SCRIPT_VAR = "FABRICS_DOUBLE_SCRIPT"
STRATEGIES_DIR = Path(__file__).resolve().parents[1] / "sim" / "bench" / "strategies"
sys.path.insert(0, str(STRATEGIES_DIR))

import fabrics_wire as wire  # noqa: E402
import fabrics_worker  # noqa: E402


class DoublePlanner:
    """A PD attractor in joint space (a test double, not fabrics), scripted by the setup."""

    def __init__(self, setup: dict[str, Any]) -> None:
        self.script = json.loads(os.environ.get(SCRIPT_VAR, "{}"))
        if self.script.get("print_at_build"):
            print("Setting exection energy (printed by the double while it builds)")
        if self.script.get("fail_build"):
            raise RuntimeError("the double was told to fail its build")
        self.lengths = np.array(setup["lengths"], dtype=float)
        self.n, self.m = len(self.lengths), int(setup["n_obstacles"])
        self.point_list = [(int(k), float(s)) for k, s in setup["points"]]
        self.n_points = len(self.point_list)
        self.gain = float(self.script.get("gain", 20.0))
        self.tick = 0
        self.info = {"build_seconds": 0.0, "points": self.n_points, "double": True}

    def action(self, tick: wire.Tick) -> wire.Action:
        k, s = self.tick, self.script
        self.tick += 1
        if k == s.get("crash_at"):
            os._exit(3)
        if k == s.get("hang_at"):
            time.sleep(3600)
        if k == s.get("raise_at"):
            raise ValueError(f"the double was told to fail at tick {k}")
        if k in s.get("nan_at", []):
            return wire.Action(np.full(self.n, np.nan), float("nan"), 0.0)
        if k in s.get("zero_at", []):
            return wire.Action(np.zeros(self.n), float(s.get("zero_magnitude", 1e7)), 0.0)
        qddot = self.gain * (tick.goal - tick.q) - 2.0 * np.sqrt(self.gain) * tick.qdot
        return wire.Action(qddot, float(np.linalg.norm(qddot)), 1e-5)

    def points(self, q: np.ndarray) -> np.ndarray:
        out = []
        for link, s in self.point_list:
            a = np.cumsum(q)
            base = sum(
                self.lengths[j] * np.array([np.cos(a[j]), np.sin(a[j])]) for j in range(link)
            )
            out.append(base + s * np.array([np.cos(a[link]), np.sin(a[link])]))
        return np.array(out)


if __name__ == "__main__":
    proto_in, proto_out = fabrics_worker.protocol_streams()
    raise SystemExit(
        fabrics_worker.serve(DoublePlanner, fabrics_worker.reader(proto_in), proto_out.write)
    )
