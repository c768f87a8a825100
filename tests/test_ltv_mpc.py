"""Seed 003's LTV-MPC (eqs 10-15): its pieces against independent computations.

References and tolerances:

* the linearisation (eq 11) against the model: f(x0 + dx, u0 + du) - (A (x0 + dx) + B (u0 + du)
  + c) is second order (its ratio for dx and dx / 2 is about 4);
* the condensed prediction (step 4) equals stepping the augmented discrete model (eqs 12-13)
  one step at a time, to 1e-9;
* where no bound is active the OSQP solution equals the unconstrained minimum -P^-1 q to 1e-5
  of the steer scale; with a tight steer-rate bound the solution meets it (1e-6) and its cost
  is not above any of 2000 feasible points sampled in the box.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers.path.ltv_mpc import (MpcBounds, MpcModel, MpcQP, MpcWeights, augment, constraints, derivatives,
                                      discretise, linearise, prediction, quadratic_program, unconstrained_solution)

CAR = MpcModel(m=1704.7, iz=3408.1, a=1.035, b=1.655, c_front=93642.0 / 2, c_rear=73392.0 / 2)  # seed 003 table
X0 = np.array([0.2, 20.0, 0.02, 0.05, 10.0, 0.5])
NP, NC, T = 25, 5, 0.05


def test_linearisation_error_is_second_order():
    a, b, c = linearise(X0, 0.01, CAR)
    rng = np.random.default_rng(0)
    dx, du = rng.normal(0, [0.05, 0.2, 0.01, 0.02, 0.1, 0.1]), 0.005
    err = [np.linalg.norm(derivatives(X0 + s * dx, 0.01 + s * du, CAR) - (a @ (X0 + s * dx) + b * (0.01 + s * du) + c))
           for s in (1.0, 0.5)]
    assert err[0] / err[1] == pytest.approx(4.0, rel=0.1)


def _system():
    a, b, c = linearise(X0, 0.01, CAR)
    return augment(*discretise(a, b, c, T))


def test_condensed_prediction_equals_stepping_the_model():
    a_hat, b_hat, c_hat, q_hat = _system()
    psi, theta, gamma = prediction(a_hat, b_hat, c_hat, q_hat, NP, NC)
    xi = np.r_[X0, 0.01]
    du = np.array([0.002, -0.001, 0.0005, 0.0, 0.001])
    eta = psi @ xi + theta @ du + gamma
    state, stepped = xi.copy(), []
    for k in range(NP):
        state = a_hat @ state + b_hat * (du[k] if k < NC else 0.0) + c_hat
        stepped.append(q_hat @ state)
    np.testing.assert_allclose(eta, np.concatenate(stepped), rtol=0, atol=1e-9)


def _problem(bounds: MpcBounds, y_ref: float = 1.0):
    a_hat, b_hat, c_hat, q_hat = _system()
    psi, theta, gamma = prediction(a_hat, b_hat, c_hat, q_hat, NP, NC)
    eta_ref = np.tile([0.0, y_ref], NP)
    p, q, free = quadratic_program(psi, theta, gamma, np.r_[X0, 0.01], eta_ref, 0.01, MpcWeights(), NP, NC)
    a, lo, hi = constraints(theta, free, 0.01, bounds, NC)
    return p, q, a, lo, hi


def test_qp_equals_the_unconstrained_minimum_where_bounds_are_inactive():
    loose = MpcBounds(steer=1.0, increment=1.0, lateral_error=100.0)
    p, q, a, lo, hi = _problem(loose)
    exact = unconstrained_solution(p, q)
    assert np.all(a @ exact >= lo - 1e-9) and np.all(a @ exact <= hi + 1e-9)
    z, status = MpcQP(NC, NP).solve(p, q, a, lo, hi)
    assert z is not None, status
    np.testing.assert_allclose(z, exact, rtol=0, atol=1e-5 * 0.01)


def test_bounded_qp_meets_its_bounds_and_no_sampled_point_is_better():
    tight = MpcBounds(steer=np.radians(25.0), increment=np.radians(0.1), lateral_error=100.0)
    p, q, a, lo, hi = _problem(tight, y_ref=3.0)
    z, status = MpcQP(NC, NP).solve(p, q, a, lo, hi)
    assert z is not None, status
    assert np.all(a @ z >= lo - 1e-6) and np.all(a @ z <= hi + 1e-6)
    assert np.max(np.abs(z[:NC])) == pytest.approx(np.radians(0.1), rel=1e-3)      # the rate bound binds
    cost = lambda v: 0.5 * v @ p @ v + q @ v
    rng = np.random.default_rng(1)
    samples = np.c_[rng.uniform(-tight.increment, tight.increment, (2000, NC)), np.zeros(2000)]
    feasible = [s for s in samples if np.all(a @ s >= lo) and np.all(a @ s <= hi)]
    assert len(feasible) > 100
    assert cost(z) <= min(cost(s) for s in feasible) + 1e-9 * abs(cost(z))


def test_closed_loop_on_its_own_model_reaches_a_lateral_offset():
    """The MPC at 20 Hz on the nonlinear model of eq 10 (RK4, 1 ms), from Y = 0 to a straight
    reference Y = 3.5 m at 20 m/s: within 0.05 m and 0.5 deg of heading after 5 s, every steer
    and increment within its bound, every QP solved."""
    from controllers.path.ltv_mpc import mpc_step
    bounds, weights = MpcBounds(), MpcWeights()
    qp = MpcQP(NC, NP)
    x, u = np.array([0.0, 20.0, 0.0, 0.0, 0.0, 0.0]), 0.0
    eta_ref = np.tile([0.0, 3.5], NP)
    steps = []
    for _ in range(int(5.0 / T)):
        s = mpc_step(x, u, eta_ref, CAR, weights, bounds, NP, NC, T, qp)
        steps.append(s)
        assert abs(s.steer - u) <= bounds.increment + 1e-9 and abs(s.steer) <= bounds.steer + 1e-12
        u = s.steer
        for _ in range(int(T / 0.001)):
            k1 = derivatives(x, u, CAR)
            k2 = derivatives(x + 0.0005 * k1, u, CAR)
            k3 = derivatives(x + 0.0005 * k2, u, CAR)
            k4 = derivatives(x + 0.001 * k3, u, CAR)
            x = x + 0.001 / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert all(s.solved for s in steps)
    assert abs(x[5] - 3.5) < 0.05 and abs(np.degrees(x[2])) < 0.5


def test_the_closed_form_jacobian_equals_central_differences():
    # Reference: central differences of eq 10 (controllers.common.jacobian), at a state in a
    # turn and one below the speed floor (where the clamped vx is constant); 1e-6 relative to
    # each row's largest entry (the differences' own truncation error is about 1e-8).
    from controllers.common.jacobian import central_difference
    from controllers.path.ltv_mpc import N_STATE, STATE_SCALE, jacobian
    for x, u in ((X0, 0.01), (np.array([0.05, 0.6, 0.3, 0.1, 2.0, -1.0]), -0.02)):
        numeric = central_difference(lambda z: derivatives(z[:N_STATE], z[N_STATE], CAR), np.r_[x, u],
                                     scale=np.r_[STATE_SCALE, 0.01])
        exact = jacobian(x, u, CAR)
        scale = np.maximum(np.max(np.abs(numeric), axis=1, keepdims=True), 1e-9)
        np.testing.assert_allclose(exact / scale, numeric / scale, rtol=0, atol=1e-6)
