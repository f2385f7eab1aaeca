"""PlanarArm's acceleration and jerk limits: validation, repr, cache key, the default of none."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm


def test_no_rate_limits_by_default() -> None:
    arm = PlanarArm((10.0, 7.0))
    assert arm.max_joint_accel is None and arm.max_joint_jerk is None
    assert not arm.rate_limited
    assert repr(arm) == "PlanarArm(lengths=(10.0, 7.0), link_radius=0.0)"


def test_scalar_and_per_joint_limits() -> None:
    arm = PlanarArm((3.0, 2.0, 1.0), max_joint_accel=2, max_joint_jerk=(20.0, 10.0, 5.0))
    assert arm.rate_limited
    np.testing.assert_array_equal(arm.max_joint_accel, [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(arm.max_joint_jerk, [20.0, 10.0, 5.0])
    with pytest.raises(ValueError):
        arm.max_joint_accel[0] = 3.0  # type: ignore[index]
    assert "max_joint_accel=2.0" in repr(arm)
    assert "max_joint_jerk=(20.0, 10.0, 5.0)" in repr(arm)
    assert PlanarArm((1.0, 1.0), max_joint_jerk=7.0).max_joint_accel is None


@pytest.mark.parametrize(
    "value",
    [0.0, -1.0, math.inf, math.nan, (1.0, 2.0), (1.0, 0.0, 1.0), (1.0, 2.0, 3.0, 4.0), "2", True],
)
@pytest.mark.parametrize("name", ["max_joint_accel", "max_joint_jerk"])
def test_bad_rate_limits_raise(name: str, value: object) -> None:
    with pytest.raises(InputError, match=name):
        PlanarArm((3.0, 2.0, 1.0), **{name: value})  # type: ignore[arg-type]


def test_cache_key_tells_rate_limits_apart() -> None:
    arms = [
        PlanarArm((3.0, 2.0)),
        PlanarArm((3.0, 2.0), max_joint_accel=2.0),
        PlanarArm((3.0, 2.0), max_joint_accel=3.0),
        PlanarArm((3.0, 2.0), max_joint_jerk=2.0),
        PlanarArm((3.0, 2.0), max_joint_accel=2.0, max_joint_jerk=20.0),
    ]
    assert len({a.cache_key for a in arms}) == len(arms)
    assert PlanarArm((3.0, 2.0), max_joint_accel=2.0).cache_key == arms[1].cache_key
