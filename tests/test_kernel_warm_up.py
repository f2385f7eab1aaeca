"""The compiled kernels' warm-up covers what a control loop calls: after ``jit.warm_up()`` an
episode compiles nothing more (a kernel first specialised mid-episode stops that tick for the
compiler, 1-4 s uncached, and under measured latency the arm holds still meanwhile), also when
its plans are made in a worker process and their strips come back pickled."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from elastic import jit

pytestmark = pytest.mark.skipif(not jit.available(), reason="numba (the fast extra) is absent")

_SCRIPT = """
import json
import numba
from elastic import jit
from elastic.geometry import clearance_kernels, clearance_witness_kernels, distance_kernels
from elastic.geometry import self_collision_kernels
from elastic.planners import grid_astar_kernels, segment_kernels
from elastic.strip import strip_kernels
from sim.episode import EpisodeConfig, run_episode

def signatures():
    out = {}
    for module in (clearance_kernels, clearance_witness_kernels, distance_kernels,
                   self_collision_kernels, grid_astar_kernels, segment_kernels, strip_kernels):
        for name, f in vars(module).items():
            if isinstance(f, numba.core.registry.CPUDispatcher):
                out[module.__name__ + "." + name] = [str(s) for s in f.signatures]
    return out

jit.warm_up()
before = signatures()
for mode in ("moving", "crossing", "mixed"):
    for seed in (0, 1):
        run_episode(EpisodeConfig(mode=mode, seed=seed, n_obstacles=6, duration=4.0))
new = {k: v for k, v in signatures().items() if v != before.get(k)}
# plans beside the loop: the scene goes to the worker and the strip comes back, both pickled;
# counted from the first controller built (it warms its planners for its arm, the 3link's grid)
from sim.episode import elastic_controller
built = []
def factory(arm, goal, config):
    ctrl = elastic_controller(arm, goal, config)
    if not built:
        built.append(signatures())
    return ctrl
for arm in ("paper", "3link"):
    built.clear()
    run_episode(EpisodeConfig(mode="moving", seed=0, duration=2.0, arm=arm, latency="measured"),
                controller_factory=factory)
    new.update({k: v for k, v in signatures().items() if v != built[0].get(k)})
print(json.dumps(new))
"""


def test_an_episode_after_warm_up_compiles_no_new_kernel() -> None:
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run(
        [sys.executable, "-c", _SCRIPT], cwd=root, capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr
    new = json.loads(out.stdout.strip().splitlines()[-1])
    assert new == {}, f"kernels specialised after warm-up: {sorted(new)}"
