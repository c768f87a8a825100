"""Seed 003's fault-tolerant allocation (eqs 23-27).

References and tolerances: healthy and without active bounds, with heavy demand weights the
delivered torques meet v = B T to 1e-2 N m (the soft equality: priority 1e6) and equal seed
000's minimum-workload closed form (the same objective when all eta = 1) to 1e-2 N m; OSQP equals the closed form where no bound is
active (1e-4 N m); a lost motor (eta 0) gets no command and the other three still make the
demand; with active bounds OSQP's solution meets them and no sampled feasible point is better.
"""

from __future__ import annotations

import numpy as np

from controllers.allocation.fault_tolerant import (FaultTolerantQP, effectiveness, objective,
                                                   unconstrained_allocation)
from controllers.allocation.workload import analytic_allocation, constraint_matrix, workload_weights

R, BF, BR = 0.32, 1.565, 1.565
FZ, MU = np.array([4600.0, 4000.0, 4300.0, 3700.0]), np.full(4, 0.3)
HEAVY = (1e6, 1e6)
V = np.array([300.0, 600.0])


def test_healthy_it_is_seed_000s_minimum_workload():
    b = effectiveness(np.ones(4), BF, BR, R)
    q, btw = objective(np.ones(4), MU, FZ, R, b, HEAVY)
    t = unconstrained_allocation(V, q, btw)
    np.testing.assert_allclose(b @ t, V, atol=1e-2)
    ref = analytic_allocation(V[0], V[1], workload_weights(MU, FZ, R), constraint_matrix(BF, BR, R))
    np.testing.assert_allclose(t, ref, atol=1e-2)


def test_osqp_equals_the_closed_form_where_bounds_are_inactive():
    eta = np.array([1.0, 0.5, 0.3, 1.0])
    b = effectiveness(eta, BF, BR, R)
    q, btw = objective(eta, MU, FZ, R, b, (100.0, 100.0))
    exact = unconstrained_allocation(V, q, btw)
    t = FaultTolerantQP().solve(V, q, btw, np.full(4, -1e4), np.full(4, 1e4))
    np.testing.assert_allclose(t, exact, atol=1e-4)


def test_a_lost_motor_gets_nothing_and_the_others_make_the_demand():
    eta = np.array([1.0, 1.0, 1.0, 0.0])
    b = effectiveness(eta, BF, BR, R)
    q, btw = objective(eta, MU, FZ, R, b, HEAVY)
    t = unconstrained_allocation(V, q, btw)
    assert abs(t[3]) < 1e-3 * np.max(np.abs(t))
    np.testing.assert_allclose(b @ t, V, atol=1e-2)


def test_bounded_solution_is_feasible_and_no_sampled_point_is_better():
    eta = np.array([1.0, 0.5, 0.3, 1.0])
    b = effectiveness(eta, BF, BR, R)
    q, btw = objective(eta, MU, FZ, R, b, (100.0, 100.0))
    lo, hi = np.full(4, -150.0), np.full(4, 150.0)
    t = FaultTolerantQP().solve(np.array([400.0, 1500.0]), q, btw, lo, hi)
    assert t is not None and np.all(t >= lo - 1e-9) and np.all(t <= hi + 1e-9)
    v = np.array([400.0, 1500.0])
    cost = lambda x: x @ q @ x - 2.0 * (btw @ v) @ x
    samples = np.random.default_rng(0).uniform(lo, hi, (5000, 4))
    assert cost(t) <= np.min([cost(s) for s in samples]) + 1e-6 * abs(cost(t))


def test_the_plug_in_never_commands_more_than_the_friction_ellipse_leaves():
    # Reference: the friction ellipse, |Fx| <= sqrt((mu Fz)^2 - Fy^2) per wheel. A yaw moment
    # demand far beyond what mu 0.3 can make (and a lateral force of 60 % of the axle's
    # grip) must be clipped to max_utilisation of that remainder, on every wheel; with the
    # bound off, the motors' limits alone let the QP exceed it (the seed's allocation).
    from conftest import plugin_context
    from controllers.allocation.fault_tolerant import FaultTolerantAllocation, FaultTolerantOptions
    from controllers.common.planar import PlanarParams, wheel_loads
    from vehsim.ecu_api import ChassisDemand, DriverDemand, Inputs, SensorFrame

    ctx = plugin_context("seed003_ev", road_mu=0.3)
    p = PlanarParams.from_calibration(ctx.calibration)
    fz = wheel_loads(0.0, 0.0, p)
    fyf, fyr = 0.6 * 0.3 * (fz[0] + fz[1]), 0.6 * 0.3 * (fz[2] + fz[3])
    bus = np.array([1.0, 1.0, 1.0, 0.0, fyf, fyr])
    inputs = Inputs(bus, {"eta": slice(0, 4), "fy_front": 4, "fy_rear": 5})
    frame = SensorFrame(t=5.0, accel=np.array([0.0, 0.0, 9.81]), gyro=np.zeros(3), wheel_speed=np.full(4, 60.0),
                        wheel_accel=np.zeros(4), steer=np.zeros(4), steering_wheel_angle=0.0,
                        motor_torque=np.zeros(4), brake_pressure=np.zeros(4))
    radius = ctx.vehicle.wheel.rolling_radius
    fy = np.array([fyf * fz[0] / (fz[0] + fz[1]), fyf * fz[1] / (fz[0] + fz[1]),
                   fyr * fz[2] / (fz[2] + fz[3]), fyr * fz[3] / (fz[2] + fz[3])])
    limit = 0.8 * np.sqrt((0.3 * fz) ** 2 - fy ** 2) * radius
    demand = ChassisDemand(fx=0.0, mz=8000.0)
    for bound in (True, False):
        alloc = FaultTolerantAllocation(FaultTolerantOptions(friction_bound=bound))
        alloc.reset(ctx)
        cmd, _ = alloc.update(5.0, frame, inputs, demand, DriverDemand())
        if bound:
            assert np.all(np.abs(cmd.torque) <= limit + 1e-6), (cmd.torque, limit)
            assert np.max(np.abs(cmd.torque[:3]) / limit[:3]) > 0.99     # and uses what there is
        else:
            assert np.any(np.abs(cmd.torque) > limit * 1.2)
