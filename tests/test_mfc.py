"""Model following control (controllers/traction/mfc.py; seed 002 section 2.5.4, eq 2.17, Hori 2004).

Reference: the independent quarter-car model of tests/test_mtte.py (``QuarterCar``: J omega_dot
= T - r F, M V_dot = F, Magic-Formula-like curve peaking at slip 0.109, 10 ms motor lag, the
ECU's J, r and M = m / 4 of seed000_ev, wheel load 700 N so that 100 N m slips at mu 0.3), and
for the loop itself a wheel spinning against a constant tyre force. Known answers, tolerances:

* the loop (constant tyre force F0 = 400 N, no motor lag, 300 N m demanded): the feedback torque
  settles at T* - T_ss, T_ss = r F0 J_n / (J_n - J) (the wheel accelerates like its model; 1e-4
  relative) and overshoots by exp(-pi zeta / sqrt(1 - zeta^2)), zeta = 1 / (2 sqrt(beta K_p
  tau)) = 0.394, beta = 1/J - 1/J_n (analytic 26.4 %, measured 26.1 %: within 1.5 points);
  omega_n = sqrt(beta K_p / tau) = 12.7 rad/s for seed000_ev at the defaults (1e-3).
* adhesion (100 N m, mu 1): the output stays within 3 % of the demand (measured 2.2 %: the tyre's
  own slip grows with the speed, which the adhesion model does not know).
* seed 3.3.2 (100 N m, mu 1 -> 0.3 at 2 s): the uncontrolled wheel spins (slip > 0.9 at 6 s); with
  MFC the slip peaks at 0.48 (asserted <= 0.55; Hori's "slip <= 0.4" at K_p 20, tau 0.1 s does
  not quite hold on this wheel) and oscillates (under-damped, zeta 0.39) about 0.15 over 4-6 s
  (asserted mean <= 0.2).
* far beyond the grip (400 N m on mu 0.3 from rest): the claim "the slip settles near the curve's
  peak" does not hold for MFC: the slip speed r omega - V settles at r (T* - T) / K_p (known
  answer within 5 %: measured 6.24 m/s against 6.05, the rest is the offset the model gathered
  while the loop rang), so the slip is still 0.78 at 8 s (asserted > 0.5).
* braking: exact mirror of driving at the update (wheel rolling backwards: speed, torques and
  acceleration negated; bit for bit); closed loop from 15 m/s with -150 N m on mu 0.3 the
  uncontrolled wheel locks (slip < -0.9 by 2 s), MFC's stays above -0.2 (measured: -0.153 at
  its first swing) and is -0.106 at 4 s (asserted > -0.12).
* coordination on split mu (left mu 0.1, right mu 1, 150 N m each): with yaw_moment_limit 200 N m
  the yaw moment the outputs add is <= 200 N m at every update (1e-9).
* options: a bad value is a ConfigError naming the field; inf is a valid yaw_moment_limit.
* full car (seed000_ev on ice, 1600 N m step from rest, production sensors, 16384-count 1 kHz
  encoder, passthrough -> mfc_traction, 3 s): measured speed 1.436 m/s against 1.44 uncontrolled
  (MFC does not add traction at K_p 20: the slip speed e_ss ~ 300 N m / 20 = 15 rad/s), final
  slips 4.2-4.7 against 49-71 (the spin is bounded). Asserted: speed >= 0.95 x uncontrolled,
  every final slip <= 0.2 x the smallest uncontrolled one.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_mtte import CTX, MU_DROP, at, const, launch_on_ice, simulate

from controllers.traction.coordination import yaw_moment
from controllers.traction.mfc import MfcOptions, ModelFollowing
from vehsim.config import from_mapping
from vehsim.ecu_api import ActuatorCommand, ConfigError, SensorFrame

J = CTX.calibration.vehicle.wheel.spin_inertia
R = float(CTX.calibration.tyre.rolling_radius[0])
J_N = J + R * R * CTX.calibration.vehicle.mass.total / 4.0      # adhesion inertia, four equal torques
BETA = 1.0 / J - 1.0 / J_N


def mfc(**options) -> ModelFollowing:
    p = ModelFollowing(MfcOptions(**options))
    p.reset(CTX)
    return p


def frame(t, speed, accel, torque) -> SensorFrame:
    return SensorFrame(t=t, accel=np.zeros(3), gyro=np.zeros(3), wheel_speed=np.asarray(speed, float),
                       wheel_accel=np.asarray(accel, float), steer=np.zeros(4), steering_wheel_angle=0.0,
                       motor_torque=np.asarray(torque, float), brake_pressure=np.zeros(4))


def test_the_loop_settles_and_rings_as_derived():
    o = MfcOptions()
    zeta = 1.0 / (2.0 * math.sqrt(BETA * o.gain * o.time_constant))
    assert math.sqrt(BETA * o.gain / o.time_constant) == pytest.approx(12.706, rel=1e-3)
    assert zeta == pytest.approx(0.3935, rel=1e-3)
    p, speed, prev, torque, force, demand = mfc(), 50.0, 50.0, 0.0, 400.0, 300.0
    feedback = []
    for k in range(3000):                       # a spinning wheel, constant tyre force, ideal motor
        cmd, log = p.update(k * 1e-3, frame(k * 1e-3, [speed] * 4, [(speed - prev) / 1e-3] * 4, [torque] * 4),
                            None, ActuatorCommand(torque=np.full(4, demand)), None)
        prev, torque = speed, float(cmd.torque[0])
        feedback.append(log["feedback_torque"][0])
        speed += 1e-3 * (torque - R * force) / J
    settled = demand - R * force * J_N / (J_N - J)
    assert feedback[-1] == pytest.approx(settled, rel=1e-4)
    overshoot = max(feedback) / settled - 1.0
    assert overshoot == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta)), abs=0.015)


def test_in_adhesion_the_demand_passes_within_3_percent():
    res = simulate(mfc(), const(100.0), lambda t, i: 1.0, 2.0)
    assert np.abs(res["cmd"] / res["demand"] - 1.0).max() <= 0.03
    assert np.all(res["cmd"] <= res["demand"])


def test_the_seed_mu_drop_bounds_the_slip():
    free = simulate(None, const(100.0), MU_DROP, 6.0)
    res = simulate(mfc(), const(100.0), MU_DROP, 6.0)
    assert at(free, "slip", 6.0) > 0.9
    assert res["slip"][2000:, 0].max() <= 0.55, res["slip"][2000:, 0].max()
    assert res["slip"][4000:, 0].mean() <= 0.2


def test_beyond_the_grip_the_slip_speed_settles_at_the_excess_over_the_gain():
    o = MfcOptions()
    res = simulate(mfc(), const(400.0), lambda t, i: 0.3, 8.0)
    slip_speed = res["V"][-1, 0] / (1.0 - res["slip"][-1, 0]) - res["V"][-1, 0]     # r omega - V
    expected = R * (400.0 - res["cmd"][-1, 0]) / o.gain
    assert slip_speed == pytest.approx(expected, rel=0.05)
    assert at(res, "slip", 8.0) > 0.5                                  # not near the peak: does not hold


def test_braking_mirrors_driving():
    drive, brake = mfc(), mfc()
    rng = np.random.default_rng(6)
    speed = np.full(4, 20.0)
    for k in range(3000):
        q, tm = rng.uniform(0, 400, 4) * (rng.random(4) > 0.05), rng.uniform(0, 400, 4)
        accel = rng.uniform(-200, 200, 4)
        speed = speed + 1e-3 * accel
        out_d, log_d = drive.update(k * 1e-3, frame(k * 1e-3, speed, accel, tm), None, ActuatorCommand(torque=q), None)
        out_b, log_b = brake.update(k * 1e-3, frame(k * 1e-3, -speed, -accel, -tm), None,
                                    ActuatorCommand(torque=-q), None)
        np.testing.assert_array_equal(out_b.torque, -out_d.torque)
        np.testing.assert_array_equal(log_b["model_speed"], -log_d["model_speed"])
    free = simulate(None, const(-150.0), lambda t, i: 0.3, 4.0, v0=15.0)
    res = simulate(mfc(), const(-150.0), lambda t, i: 0.3, 4.0, v0=15.0)
    assert at(free, "slip", 2.0) < -0.9
    assert res["slip"][:, 0].min() > -0.2, res["slip"][:, 0].min()
    assert at(res, "slip", 4.0) > -0.12


def test_yaw_coordination_holds_its_limit_on_split_mu():
    y, radius = CTX.calibration.wheel_xy[:, 1], CTX.calibration.tyre.rolling_radius
    res = simulate(mfc(yaw_moment_limit=200.0), const(150.0), lambda t, i: 0.1 if i in (0, 2) else 1.0, 2.0)
    added = [yaw_moment(c, y, radius) - yaw_moment(d, y, radius) for c, d in zip(res["cmd"], res["demand"])]
    assert max(abs(a) for a in added) <= 200.0 * (1.0 + 1e-9)
    scale = np.array([log["yaw_scale"] for log in res["logs"]])
    assert scale[:, [1, 3]].min() < 1.0 and np.all(scale[:, [0, 2]] == 1.0)


@pytest.mark.parametrize("field, value", [("gain", -1.0), ("time_constant", "fast"), ("yaw_moment_limit", -5.0),
                                          ("rate_hz", 0.0), ("pressure_deadband", math.nan)])
def test_bad_options_name_the_field(field, value):
    with pytest.raises(ConfigError) as err:
        from_mapping(MfcOptions, {field: value}, "scenario.toml", "controllers[1].options")
    assert f"controllers[1].options.{field}" in str(err.value)
    assert from_mapping(MfcOptions, {"yaw_moment_limit": math.inf}).yaw_moment_limit == math.inf


def test_full_car_launch_on_ice(tmp_path):
    v_free, slip_free = launch_on_ice(tmp_path, None)
    v_tc, slip_tc = launch_on_ice(tmp_path, "mfc_traction")
    assert v_tc >= 0.95 * v_free, (v_tc, v_free)
    assert max(abs(k) for k in slip_tc.values()) <= 0.2 * min(slip_free.values()), (slip_tc, slip_free)
