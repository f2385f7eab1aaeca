"""A property of the lookahead: at every tick of random short episodes, the committed
continuation starts at ``q_now``, passes through the command at ``dt``, covers ``dt + H`` and is
clear of that tick's prediction inflated by the margin, checked densely in time by the tests'
independent checker (tests/spacetime_dense.py, ``dense_margin_discs``: 1 ms samples, its own
interpolation, kinematics, distances and margin formula); a tick without one has counted a loss
of the invariant."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from bezier.paper import GOAL, PARK
from elastic import GlobalPlanner, PlanarArm, Replanner
from elastic.spacetime import DEFAULT_MARGIN
from tests.moving_world import MovingWorld
from tests.spacetime_dense import dense_margin_discs

ARM = PlanarArm((10.0, 7.0), link_radius=0.1)
DT = 0.01


@settings(max_examples=6, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 10_000),
    count=st.integers(3, 6),
    speed=st.floats(1.0, 3.0),
)
def test_every_committed_continuation_is_clear_of_the_inflated_prediction(
    seed: int, count: int, speed: float
) -> None:
    world = MovingWorld.random(seed, count, radius=(1.0, 1.8), speed=(speed, speed), half=16.0,
                               arm=ARM, keep_clear=[PARK, GOAL], gap=1.0)  # fmt: skip
    rp = Replanner(ARM, GOAL, GlobalPlanner(ARM, 5.0), GlobalPlanner(ARM, 5.0))
    horizon = rp.lookahead.horizon if rp.lookahead else 0.0
    m = DEFAULT_MARGIN
    q = np.array(PARK, dtype=float)
    for _ in range(60):
        scene = world.snapshot()
        cmd = rp.step(q, scene, DT)
        motion = rp.continuation
        if motion is None:
            assert rp.invariant_losses >= 1
        else:
            np.testing.assert_array_equal(motion.start, q)
            assert np.max(np.abs(motion.at(DT) - cmd.q)) < 1e-9
            assert motion.duration >= DT + horizon - 1e-9
            worst, when = dense_margin_discs(ARM, scene, motion.times, motion.configs,
                                             m.epsilon, m.accel, m.factor_v)  # fmt: skip
            assert worst > 0.0, (rp.time, when, worst)
        q = cmd.q
        world.step(DT)
