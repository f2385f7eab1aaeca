"""wrap_angle: the one convention, (-pi, pi]."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from elastic.geometry.angles import wrap_angle


def test_half_turns_map_to_plus_pi() -> None:
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi) == math.pi


def test_shape_preserved_and_nan_propagates() -> None:
    out = wrap_angle(np.zeros((3, 2)))
    assert out.shape == (3, 2)
    assert np.isnan(wrap_angle(math.nan))


@given(st.floats(min_value=-1e6, max_value=1e6))
def test_result_in_range_and_equal_modulo_two_pi(a: float) -> None:
    w = float(wrap_angle(a))
    assert -math.pi < w <= math.pi
    turns = (a - w) / (2 * math.pi)
    assert abs(turns - round(turns)) < 1e-6
