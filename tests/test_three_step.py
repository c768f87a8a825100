"""Seed 000's three-step yaw controller (eqs 39-42) on the model it is designed on.

Reference: the closed loop of the two-degree-of-freedom model (eqs 33-34) with the law's
front force and yaw moment applied exactly must follow eqs 39-40, whose error obeys
e'' + Kp e' + Ki e = 0: the simulated errors (RK4, 1 ms) equal that ODE's solution from the same
initial error to 1e-6 of the initial error, for a constant and for a moving reference. The
quasi-steady part alone holds a steady state; eq 42 inverts the linear tyre exactly and stops
at the peak slip angle.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers.common.bicycle import BicycleModel
from controllers.yaw.three_step import ThreeStepGains, inverse_tyre_steer, three_step

CAR = BicycleModel(mass=1412.0, yaw_inertia=1536.7, lf=1.015, lr=1.895, c_front=2 * 55e3, c_rear=2 * 60e3)
GAINS = ThreeStepGains(kp_beta=6.0, ki_beta=8.0, kp_yaw=8.0, ki_yaw=15.0)
VX = 20.0


def _reference(t):
    """(beta*, r*) and their rates: a smooth yaw-rate manoeuvre with zero sideslip."""
    r = 0.3 * math.sin(1.5 * t)
    return (0.0, r), (0.0, 0.45 * math.cos(1.5 * t))


def _closed_loop(t, y, rear_force_of):
    beta, r, ie_beta, ie_r = y
    ref, rate = _reference(t)
    fyr = rear_force_of(beta, r)
    out = three_step(beta, r, ref, rate, (ie_beta, ie_r), fyr, VX, CAR, GAINS)
    dbeta = (out.front_force + fyr) / (CAR.mass * VX) - r                            # eq 33
    dr = (CAR.lf * out.front_force - CAR.lr * fyr + out.yaw_moment) / CAR.yaw_inertia  # eq 34
    return [dbeta, dr, beta - ref[0], r - ref[1]]


def _error_ode(kp, ki, e0, t):
    """e'' + kp e' + ki e = 0 with e(0) = e0, e'(0) = -kp e0 (the integral starts at 0)."""
    sol = solve_ivp(lambda _, z: [z[1], -kp * z[1] - ki * z[0]], (0, t[-1]), [e0, -kp * e0], t_eval=t,
                    rtol=1e-11, atol=1e-13)
    return sol.y[0]


def test_the_errors_follow_the_designed_dynamics():
    rear = lambda beta, r: CAR.c_rear * (-(beta * VX - CAR.lr * r) / VX)               # the rear tyre, linear
    t = np.linspace(0.0, 3.0, 301)
    y0 = [0.03, 0.1, 0.0, 0.0]
    sol = solve_ivp(_closed_loop, (0, 3.0), y0, t_eval=t, args=(rear,), rtol=1e-11, atol=1e-13)
    refs = np.array([_reference(x)[0] for x in t])
    e_beta, e_r = sol.y[0] - refs[:, 0], sol.y[1] - refs[:, 1]
    np.testing.assert_allclose(e_beta, _error_ode(GAINS.kp_beta, GAINS.ki_beta, 0.03, t), atol=1e-6 * 0.03)
    np.testing.assert_allclose(e_r, _error_ode(GAINS.kp_yaw, GAINS.ki_yaw, 0.1, t), atol=1e-6 * 0.1)


def test_the_quasi_steady_part_holds_a_steady_state():
    beta, r = 0.01, 0.25
    fyr = 1500.0
    out = three_step(beta, r, (beta, r), (0.0, 0.0), (0.0, 0.0), fyr, VX, CAR, GAINS)
    assert out.feedforward == (0.0, 0.0) and out.feedback == (0.0, 0.0)
    assert (out.front_force + fyr) / (CAR.mass * VX) - r == pytest.approx(0.0, abs=1e-12)
    assert CAR.lf * out.front_force - CAR.lr * fyr + out.yaw_moment == pytest.approx(0.0, abs=1e-9)


def test_inverse_tyre_model():
    c, base = 110e3, 0.01
    add, cut = inverse_tyre_steer(2500.0, base, c, alpha_peak=0.12)
    assert not cut and math.tan(add) * c + c * base == pytest.approx(2500.0)
    add, cut = inverse_tyre_steer(30000.0, base, c, alpha_peak=0.12)
    assert cut and base + add == pytest.approx(0.12)


# ---- the plug-in ---------------------------------------------------------------------------

def _frame(yaw_rate: float, swa: float, ay: float = 0.0):
    from vehsim.ecu_api import SensorFrame
    return SensorFrame(t=0.0, accel=np.array([0.0, ay, 9.81]), gyro=np.array([0.0, 0.0, yaw_rate]),
                       wheel_speed=np.full(4, 60.0), wheel_accel=np.zeros(4), steer=np.zeros(4),
                       steering_wheel_angle=swa, motor_torque=np.zeros(4), brake_pressure=np.zeros(4))


def _plugin(road_mu=0.5, **options):
    from conftest import plugin_context
    from controllers.yaw.three_step import ThreeStepOptions, ThreeStepYaw
    ctx = plugin_context("seed000_ev", road_mu=road_mu)
    layer = ThreeStepYaw(ThreeStepOptions(stability_region=False, **options))
    layer.reset(ctx)
    return layer, ctx


def _inputs(vx: float, beta: float):
    from vehsim.ecu_api import Inputs
    return Inputs(np.array([vx, beta]), {"vx": 0, "beta": 1})


def test_plug_in_signs_reference_and_rear_steer():
    """Yaw rate above the reference: a clockwise (negative) moment, below it the opposite; a
    sideslip to the left (beta > 0) asks for less lateral force than m vx r (eq 33: beta
    then falls), one to the right for more. The reference is eq 29 bounded by eq 31 (0.85 mu g / vx
    with the calibration's mu); the rear steer is eq 38's K_vw(vx) delta_f."""
    from controllers.common.reference import YawReference
    from vehsim.ecu_api import GRAVITY, DriverDemand
    layer, ctx = _plugin()
    vx, swa = 20.0, math.radians(40.0)
    delta = swa / ctx.vehicle.steering.ratio
    bike = BicycleModel.from_calibration(ctx.calibration)
    ref = float(YawReference.from_bicycle(bike)(delta, vx, 0.5))
    assert ref == pytest.approx(min(float(YawReference.from_bicycle(bike).steady_state(delta, vx)),
                                    0.85 * 0.5 * GRAVITY / vx), rel=1e-12)
    demand = DriverDemand(steering_wheel_angle=swa, torque=500.0)
    for r, sign in ((ref + 0.1, -1.0), (ref - 0.1, 1.0)):
        layer.reset(ctx)
        out, log = layer.update(0.0, _frame(r, swa, ay=vx * r), _inputs(vx, 0.0), demand, demand)
        assert log["yaw_rate_ref"] == pytest.approx(ref, rel=1e-12)
        assert np.sign(out.mz) == sign
        assert out.steer_rear == pytest.approx(float(bike.zero_sideslip_rear_steer_gain(vx)) * delta, rel=1e-12)
        assert out.fx == pytest.approx(500.0 / ctx.vehicle.wheel.rolling_radius)
    m_vx_r = ctx.vehicle.mass.total * vx * ref
    for beta, sign in ((0.01, -1.0), (-0.01, 1.0)):
        layer.reset(ctx)
        _, log = layer.update(0.0, _frame(ref, swa, ay=vx * ref), _inputs(vx, beta), demand, demand)
        assert np.sign(log["front_force"] + log["rear_force"] - m_vx_r) == sign


def test_plug_in_passes_the_driver_on_below_its_speed():
    from vehsim.ecu_api import DriverDemand
    layer, ctx = _plugin(min_speed=5.0)
    demand = DriverDemand(steering_wheel_angle=0.5, torque=100.0, brake_pressure=3.0)
    out, _ = layer.update(0.0, _frame(0.3, 0.5), _inputs(3.0, 0.05), demand, demand)
    assert (out.mz, out.steer_rear, out.brake_pressure) == (0.0, 0.0, 3.0)
    assert out.steer_front == pytest.approx(0.5 / ctx.vehicle.steering.ratio)


def test_a_saturated_moment_moves_to_the_front_force_not_the_other_way():
    """realisable: a moment beyond its limit moves to the front force, lf Fyf + dM unchanged
    (eq 34) while the front has room; front force beyond the tyres' limit is clipped and not
    moved to the moment (understeer accepted at the limit); without the yaw-rate priority each
    is clipped alone."""
    from controllers.yaw.three_step import realisable
    lf = CAR.lf
    assert realisable(1000.0, 300.0, 5000.0, 4000.0, lf) == (1000.0, 300.0)
    f, m = realisable(1000.0, -6000.0, 5000.0, 4000.0, lf)          # the moment saturates
    assert m == -4000.0 and lf * f + m == pytest.approx(lf * 1000.0 - 6000.0, rel=1e-12)
    assert realisable(6000.0, 200.0, 5000.0, 4000.0, lf) == (5000.0, 200.0)     # the front saturates
    assert realisable(1000.0, -6000.0, 5000.0, 4000.0, lf, yaw_rate_first=False) == (1000.0, -4000.0)
