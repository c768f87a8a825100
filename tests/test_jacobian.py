"""Central-difference Jacobians (controllers.common.jacobian) against analytic ones.

References: the linear bicycle model's state matrix A (controllers.common.bicycle, closed form,
with and without pneumatic trails) for seed 004's single-track estimation model in [beta, r]
(the same linear dynamics written in sideslip: dbeta/dt = dvy/dt / v); the closed form of a
smooth nonlinear function; the batched evaluation against the column-by-column one.
Tolerances: 1e-8 (smooth function) and 1e-7 (bicycle) relative, the central difference's
error with the default step being about eps^(2/3); batched = column by column to 1e-12, its
value f(x) bit-identical.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers.common.bicycle import BicycleModel
from controllers.common.jacobian import central_difference
from controllers.estimators.state.estimation_model import (BETA, CF, CR, R, STATE_SCALE, EstimationModel,
                                                           SingleTrackParams, derivatives, measurement,
                                                           single_track_forces, transition)


def test_a_smooth_function():
    def f(x):
        return np.array([np.sin(x[0]) * x[1], np.exp(x[1]) + x[0] ** 3])

    x = np.array([0.7, -0.3])
    exact = np.array([[np.cos(x[0]) * x[1], np.sin(x[0])], [3 * x[0] ** 2, np.exp(x[1])]])
    assert np.allclose(central_difference(f, x), exact, rtol=1e-8, atol=1e-10)


def _model(trails=(0.0, 0.0)) -> EstimationModel:
    p = SingleTrackParams(m=2442.0, iz=3231.0, lf=1.439, lr=1.236, track_front=1.63, track_rear=1.63,
                          trail_front=trails[0], trail_rear=trails[1])
    return EstimationModel("single_track", p, single_track_forces)


@pytest.mark.parametrize("trails", [(0.0, 0.0), (0.035, 0.03)])
@pytest.mark.parametrize("v", [10.0, 22.0, 35.0])
def test_single_track_jacobian_is_the_bicycle_state_matrix(v, trails):
    model = _model(trails)
    p = model.params
    cf, cr = 2 * 80e3, 2 * 90e3
    bike = BicycleModel(p.m, p.iz, p.lf, p.lr, cf, cr, *trails)
    a_vy, _ = bike.state_matrices(v)          # d[vy, r]/dt = A [vy, r]
    # in [beta, r] with vy = v beta: A_beta = T A T^-1, T = diag(1 / v, 1)
    t = np.diag([1.0 / v, 1.0])
    a_beta = t @ a_vy @ np.linalg.inv(t)
    x = np.zeros(7)
    x[CF], x[CR] = cf, cr
    jac = central_difference(derivatives, x, np.array([0.0, v, 0.0, 0.0, 0.0, 0.0, 1.0]), model, scale=STATE_SCALE)
    got = jac[np.ix_([BETA, R], [BETA, R])]
    assert np.allclose(got, a_beta, rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("f", [transition, measurement])
def test_batched_equals_column_by_column(f):
    model = _model()
    x = np.array([0.2, 0.3, 0.02, 5.0, -2.0, 1.7e5, 2.2e5])
    u = np.array([0.03, 18.0, 0.5, 2.0, 0.0, 0.0, 1.0])
    args = (u, model, 0.01) if f is transition else (u, model)
    one = central_difference(f, x, *args, scale=STATE_SCALE)
    batch, value = central_difference(f, x, *args, scale=STATE_SCALE, batched=True, with_value=True)
    assert np.allclose(batch, one, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(value, f(x, *args))
