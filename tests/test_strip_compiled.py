"""The strip's compiled sweep steps against the numpy reference (``elastic.strip.deform.steps``).

Both paths run on copies of the same strip state, with and without external forces and a
posture gain: the steps, the step factors and the stored forces must agree to rounding, and
"relaxed" (no step) must be decided alike.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from bezier.paper import ARM, GOAL, PARK
from elastic import jit
from elastic.params import StripParams
from elastic.strip.deform import steps
from elastic.strip.elastic_strip import ElasticStrip
from sim.bench.tick.scenes import drifting_circles, straight_strip

pytestmark = pytest.mark.skipif(not jit.available(), reason="numba is not installed")


def _both(strip: ElasticStrip, external):
    fast, ref = copy.deepcopy(strip), copy.deepcopy(strip)
    out_fast = steps(fast._ev, fast._nodes, external)
    with jit.reference_only():
        out_ref = steps(ref._ev, ref._nodes, external)
    return (fast, out_fast), (ref, out_ref)


@pytest.mark.parametrize("posture", [0.0, 0.3])
@pytest.mark.parametrize("nodes", [3, 20, 57])
def test_steps_agree(posture, nodes):
    world = drifting_circles(6, 1, speed=1.5)
    params = StripParams(posture_gain=posture)
    strip = ElasticStrip(ARM, straight_strip(PARK, GOAL, nodes), params)
    rng = np.random.default_rng(nodes)
    for k in range(6):
        strip.update(world.scene(0.05 * k), PARK, 0.05)
        for external in (None, strip.external_forces, rng.normal(0, 0.05, strip.configs.shape)):
            (fast, a), (ref, b) = _both(strip, external)
            assert (a is None) == (b is None)
            if a is not None:
                np.testing.assert_allclose(a[0], b[0], rtol=0, atol=1e-14)
                np.testing.assert_allclose(a[1], b[1], rtol=0, atol=1e-15)
            np.testing.assert_allclose(fast._nodes.prev, ref._nodes.prev, rtol=0, atol=1e-14)


def test_a_relaxed_strip_takes_no_step_on_both_paths():
    strip = ElasticStrip(ARM, straight_strip(PARK, GOAL, 12))
    (_, a), (_, b) = _both(strip, None)  # a straight, evenly spaced strip: no force at all
    assert a is None and b is None
