"""A NaN configuration or time offset is a collision in every clearance path, compiled or numpy
(the compiled kernels' running minimum skips a NaN, so a NaN row would otherwise read as free)."""

from __future__ import annotations

import contextlib
from typing import Any

import numpy as np
import pytest

from elastic import Circle, PlanarArm, Polygon, Scene, jit

ARM = PlanarArm((10.0, 7.0), link_radius=0.1)
SCENES = {
    "discs and a polygon": Scene(
        [Circle((-8.0, 8.0), 1.0, (0.3, 0.0)), Polygon([(5, 5), (7, 5), (7, 7)], (0.0, -0.2))]
    ),
    "empty": Scene([]),
}
Q = np.array([[np.nan, 0.3], [1.0, np.inf], [1.0, 0.5], [2.0, 0.4]])
BAD = np.array([True, True, False, False])


@pytest.mark.parametrize("name", sorted(SCENES))
@pytest.mark.parametrize("path", ["numpy", "compiled"])
def test_a_non_finite_row_has_nan_clearance_and_the_others_are_untouched(name, path) -> None:
    if path == "compiled" and not jit.compiled():
        pytest.skip("numba absent or switched off")
    kern = SCENES[name].kernel(ARM)

    def ctx() -> Any:
        return jit.reference_only() if path == "numpy" else contextlib.nullcontext()

    with ctx():
        clear = kern.clearance(Q)
        rep, _ = kern.repulsion(Q, None, 2.0, 1.0)
        timed = kern.clearance(Q[2:], np.array([np.nan, 0.1]))
    assert np.isnan(clear[BAD]).all() and np.isnan(rep[BAD]).all()
    assert np.isfinite(clear[~BAD]).all() or name == "empty"
    good = kern.clearance(Q[~BAD])
    np.testing.assert_array_equal(clear[~BAD], good)
    assert np.isnan(timed[0]) and not np.isnan(timed[1])
    if SCENES[name].obstacles:
        with ctx():
            per = kern.per_obstacle(Q)
        assert np.isnan(per[BAD]).all()
