"""Seed 000's minimum-workload torque allocation (eqs 43-46).

References: the closed form of the equality-constrained quadratic (the seed's analytic
elimination) where the bounds are inactive: the QP (OSQP through qpsolvers) agrees to 1e-6 N m;
a brute-force check of the bounded QP: it meets eqs 44-46 and no feasible point sampled on the
constraint set (20 000 points) has a lower eq 43 cost, and the persistent, warm-started OSQP
problem gives the same torques (1e-3 N m); the degradation order on infeasible demands against
the LP bounds of what the box allows.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers.allocation.workload import (WorkloadQP, achievable_range, allocate, analytic_allocation,
                                             constraint_matrix, qp_allocation, torque_bounds, workload_weights)

RADIUS = 0.3
A = constraint_matrix(1.5, 1.52, RADIUS, steer_front=0.05, steer_rear=-0.02)
FZ = np.array([3800.0, 3200.0, 3600.0, 3000.0])
MU = np.array([0.8, 0.8, 0.5, 0.5])
W = workload_weights(MU, FZ, RADIUS, c=np.array([1.0, 1.0, 1.2, 1.2]))
LO, HI = torque_bounds(MU, FZ, RADIUS, np.full(4, -700.0), np.full(4, 700.0))


def cost(t):
    return float(np.sum(W * t ** 2))


@pytest.mark.parametrize("t_req, dm", [(0.0, 0.0), (800.0, 0.0), (500.0, 400.0), (-600.0, -350.0), (200.0, 900.0)])
def test_qp_equals_the_analytic_solution_where_the_bounds_are_inactive(t_req, dm):
    exact = analytic_allocation(t_req, dm, W, A)
    assert np.all(exact > LO) and np.all(exact < HI)
    np.testing.assert_allclose(A @ exact, [t_req, dm], atol=1e-9)
    np.testing.assert_allclose(qp_allocation(t_req, dm, W, A, LO, HI), exact, atol=1e-6)
    assert allocate(t_req, dm, W, A, LO, HI).bounded is False


def _feasible_samples(t_req, dm, n=20000, seed=3):
    """Points of {A T = b} inside the box: the particular solution plus null-space steps."""
    rng = np.random.default_rng(seed)
    base = np.linalg.lstsq(A, [t_req, dm], rcond=None)[0]
    null = np.linalg.svd(A)[2][2:]                  # (2, 4) basis of A's null space
    pts = base + rng.uniform(-1500.0, 1500.0, (n, 2)) @ null
    inside = np.all((pts >= LO) & (pts <= HI), axis=1)
    return pts[inside]


@pytest.mark.parametrize("t_req, dm", [(2000.0, 300.0), (1500.0, 1200.0), (-1800.0, 500.0)])
def test_bounded_qp_is_feasible_and_no_sampled_point_is_better(t_req, dm):
    x = qp_allocation(t_req, dm, W, A, LO, HI)
    assert x is not None
    np.testing.assert_allclose(A @ x, [t_req, dm], atol=1e-3)
    assert np.all(x >= LO - 1e-9) and np.all(x <= HI + 1e-9)
    assert np.any(np.isclose(x, LO, atol=1e-3) | np.isclose(x, HI, atol=1e-3))    # a bound is active
    pts = _feasible_samples(t_req, dm)
    assert len(pts) > 100
    assert cost(x) <= min(cost(p) for p in pts) * (1 + 1e-6)
    persistent = WorkloadQP()
    persistent.solve(0.0, 0.0, W, A, LO, HI)                     # a previous call to warm-start from
    np.testing.assert_allclose(persistent.solve(t_req, dm, W, A, LO, HI), x, atol=1e-3)


def test_an_infeasible_yaw_moment_gives_way_first():
    r = allocate(2000.0, 2500.0, W, A, LO, HI, gives_way="yaw_moment")     # 2390 N m at most in total
    lo, hi, _, _ = achievable_range(A, LO, HI, 1, fixed=2000.0)
    assert r.degraded == 1 and r.total == pytest.approx(2000.0, abs=1e-3)
    assert r.yaw_moment == pytest.approx(hi, rel=1e-6) and hi < 2500.0


def test_an_infeasible_total_torque_gives_way_when_asked():
    r = allocate(2000.0, 2500.0, W, A, LO, HI, gives_way="total_torque")
    lo, hi, _, _ = achievable_range(A, LO, HI, 0, fixed=2500.0)
    assert r.degraded == 1 and r.yaw_moment == pytest.approx(2500.0, abs=1e-3)
    assert r.total == pytest.approx(hi, rel=1e-6) and hi < 2000.0


def test_a_total_torque_beyond_every_bound_is_clipped_then_the_yaw_moment():
    r = allocate(1e5, 300.0, W, A, LO, HI, gives_way="yaw_moment")
    assert r.degraded == 2 and r.total == pytest.approx(float(np.sum(HI)), rel=1e-6)
    np.testing.assert_allclose(r.torque, HI, atol=1e-3)


def test_the_plug_in_meets_the_chassis_demand():
    """seed000_ev (four motors) at 0.3 g of cornering: the command's torques sum to Fx R and
    make the yaw moment of eq 45; a wheel on ice (the mu input) gets less torque."""
    from conftest import plugin_context
    from controllers.allocation.workload import WorkloadAllocation, WorkloadOptions
    from vehsim.ecu_api import ChassisDemand, Inputs, SensorFrame

    ctx = plugin_context("seed000_ev", road_mu=0.8)
    alloc = WorkloadAllocation(WorkloadOptions())
    alloc.reset(ctx)
    frame = SensorFrame(t=0.0, accel=np.array([0.5, 3.0, 9.81]), gyro=np.zeros(3), wheel_speed=np.full(4, 60.0),
                        wheel_accel=np.zeros(4), steer=np.zeros(4), steering_wheel_angle=0.0,
                        motor_torque=np.zeros(4), brake_pressure=np.zeros(4))
    up = ChassisDemand(fx=2000.0, mz=400.0, steer_front=0.03)
    r = ctx.vehicle.wheel.rolling_radius
    a = constraint_matrix(ctx.vehicle.track.front, ctx.vehicle.track.rear, r, 0.03, 0.0)
    command, log = alloc.update(0.0, frame, Inputs(np.zeros(4), {}), up, None)
    np.testing.assert_allclose(a @ command.torque, [2000.0 * r, 400.0], atol=1e-6)
    assert log["degraded"] == 0.0
    icy = Inputs(np.array([0.8, 0.8, 0.1, 0.8]), {"mu": slice(0, 4)})
    command_icy, _ = alloc.update(0.0, frame, icy, up, None)
    assert abs(command_icy.torque[2]) < abs(command.torque[2])
    np.testing.assert_allclose(a @ command_icy.torque, [2000.0 * r, 400.0], atol=1e-3)
