from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from robokin.geometry import (
    invert_transform,
    matrix_from_axis_angle,
    matrix_from_rpy,
    rpy_from_matrix,
    transform_from,
    wrap_angle,
)

angles = st.floats(-50.0, 50.0, allow_nan=False)
#: no deadline: the first example pays NumPy's warm-up, and a loaded machine misses 200 ms per example
#: with correct code; what these tests check is the values, not the speed
UNTIMED = settings(deadline=None)


@UNTIMED
@given(a=angles)
def test_wrap_angle_lands_in_the_half_open_interval_and_keeps_the_direction(a):
    w = float(wrap_angle(a))
    assert -math.pi < w <= math.pi
    assert abs(math.sin(w) - math.sin(a)) < 1e-13 and abs(math.cos(w) - math.cos(a)) < 1e-13


def test_wrap_angle_at_the_ends_of_the_interval():
    ends = np.array([math.pi, -math.pi, np.nextafter(math.pi, 4), np.nextafter(-math.pi, 0), 3 * math.pi])
    w = wrap_angle(ends)
    assert np.all(w > -math.pi) and np.all(w <= math.pi)
    assert w[0] == math.pi and w[1] == math.pi and w[3] == ends[3]


@UNTIMED
@given(r=angles, p=st.floats(-1.5, 1.5), y=angles)
def test_rpy_round_trips_through_the_matrix(r, p, y):
    R = matrix_from_rpy([r, p, y])
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(matrix_from_rpy(rpy_from_matrix(R)), R, atol=1e-9)


def test_rpy_is_urdf_fixed_axis_order():
    r, p, y = 0.1, 0.2, 0.3
    expected = (
        matrix_from_axis_angle([0, 0, 1], y)
        @ matrix_from_axis_angle([0, 1, 0], p)
        @ matrix_from_axis_angle([1, 0, 0], r)
    )
    np.testing.assert_allclose(matrix_from_rpy([r, p, y]), expected, atol=1e-15)


def test_inverse_transform_undoes_the_transform():
    T = transform_from(matrix_from_rpy([0.3, -0.2, 1.1]), [0.1, 0.2, -0.3])
    np.testing.assert_allclose(invert_transform(T) @ T, np.eye(4), atol=1e-15)
    batch = np.stack([T, T @ T])
    np.testing.assert_allclose(invert_transform(batch) @ batch, np.broadcast_to(np.eye(4), (2, 4, 4)), atol=1e-14)
