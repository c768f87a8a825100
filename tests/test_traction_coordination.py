"""The yaw-moment check of the traction and ABS controllers (controllers/traction/coordination.py).

Known answers: the yaw moment of wheel forces T / r at lateral positions y (sign: a forward
force on the right wheel turns the car left, + Mz); the scale factors that bring the added
yaw moment back to the limit exactly (1e-9), only on the side that adds it, never above 1 or
below 0; no change within the limit or with the limit off (inf); braking (negative torques)
mirrored.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.traction.coordination import yaw_moment, yaw_moment_scale

Y = np.array([0.8, -0.8, 0.78, -0.78])         # fl fr rl rr [m], + left
R = np.full(4, 0.3)


def test_yaw_moment_sign_and_size():
    assert yaw_moment([0.0, 300.0, 0.0, 0.0], Y, R) == pytest.approx(0.8 * 1000.0)     # right wheel pushes: + (left)
    assert yaw_moment([300.0, 300.0, 300.0, 300.0], Y, R) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_split_mu_excess_is_cut_to_the_limit_on_the_adding_side(sign):
    intended = sign * np.full(4, 400.0)
    limited = sign * np.array([100.0, 400.0, 80.0, 400.0])     # the left (low-mu) wheels limited
    k = yaw_moment_scale(intended, limited, Y, R, 500.0)
    out = k * limited
    added = yaw_moment(out, Y, R) - yaw_moment(intended, Y, R)
    assert abs(added) == pytest.approx(500.0, rel=1e-9)
    np.testing.assert_array_equal(k[[0, 2]], 1.0)                # the limited side is never raised
    assert np.all((k[[1, 3]] > 0.0) & (k[[1, 3]] < 1.0)) and k[1] == k[3]


def test_within_the_limit_or_off_nothing_changes():
    intended, limited = np.full(4, 400.0), np.array([350.0, 400.0, 400.0, 400.0])
    np.testing.assert_array_equal(yaw_moment_scale(intended, limited, Y, R, 1e4), 1.0)
    np.testing.assert_array_equal(yaw_moment_scale(intended, np.array([0.0, 400.0, 0.0, 400.0]), Y, R, math.inf), 1.0)
    k = yaw_moment_scale(intended, np.array([0.0, 400.0, 0.0, 400.0]), Y, R, 0.0)
    np.testing.assert_allclose(k, [1.0, 0.0, 1.0, 0.0], atol=1e-12)   # limit 0: select-low
