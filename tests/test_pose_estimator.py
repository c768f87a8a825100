"""The ECU-side pose estimator (controllers/estimators/pose.py): GNSS + dead reckoning.

References and tolerances:

* noise-free synthetic fixes with a 50 ms latency on a constant-speed circle (R = 40 m,
  20 m/s, the fixes exact): the estimate equals the analytic pose within 2 mm and 0.01 deg
  (what is left is the midpoint integration of the arc at 100 Hz); the latency handling is
  what this checks: a fix used as if it measured now would be 1 m behind;
* closed loop on the plant, the no-fault DLC at mu 0.3, 72 km/h (scenarios/dlc_72_mu0p3.toml:
  production sensors, GNSS at 10 Hz with 50 ms latency, 0.02 m position and 0.005 rad
  (0.29 deg) heading noise), sampled at the estimator's updates, against the truth channels
  x, y, yaw. A fix alone is 0.028 m (2D RMS) and 0.29 deg; the filter must not be worse than
  a fix in either, and dead reckoning over the fix's age (50-150 ms at 20 m/s: 1-3 m) must be
  bridged. Measured (seed 1): position 0.036 m RMS / 0.09 m max, heading 0.14 deg RMS /
  0.26 deg max. Asserted: position RMS < 0.08 m and max < 0.25 m (the 2D noise of one fix
  plus the dead-reckoning error over a fix interval: 0.1 s x ~0.2 m/s of lateral-velocity
  change in the lane change, with margin 2), heading RMS < 0.3 deg (one fix's noise) and
  max < 0.6 deg; and the held, unbridged fix is at least 10 x worse in position.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

import vehsim
from controllers.estimators.pose import PoseEstimator, motion
from vehsim.ecu_api import GnssFix, Inputs, SensorFrame
from vehsim.paths import SCENARIOS_DIR


def _frame(t: float, yaw_rate: float, fix: GnssFix | None) -> SensorFrame:
    z4 = np.zeros(4)
    return SensorFrame(t=t, accel=np.zeros(3), gyro=np.array([0.0, 0.0, yaw_rate]), wheel_speed=z4,
                       wheel_accel=z4, steer=z4, steering_wheel_angle=0.0, motor_torque=z4, brake_pressure=z4,
                       gnss=fix)


def test_latent_fixes_on_a_circle_give_the_analytic_pose():
    v, radius, period, latency = 20.0, 40.0, 0.01, 0.05
    r = v / radius
    truth = lambda t: (radius * math.sin(r * t), radius * (1.0 - math.cos(r * t)), r * t)
    est = PoseEstimator()
    est.reset(SimpleNamespace(period=period))
    inputs = Inputs(np.array([v]), {"vx": 0})
    fix, errors = None, []
    for k in range(400):
        t = k * period
        if k % 10 == 5:                                 # 10 Hz, each measured 50 ms before
            tf = t - latency
            x, y, h = truth(tf)
            fix = GnssFix(x, y, v * math.cos(h), v * math.sin(h), h, tf)
        out = est.update(t, _frame(t, r, fix), inputs, None)
        if out["valid"]:
            x, y, h = truth(t)
            errors.append((math.hypot(out["x"] - x, out["y"] - y), abs(out["psi"] - h)))
    errors = np.array(errors)
    assert len(errors) > 300
    assert errors[:, 0].max() < 2e-3 and math.degrees(errors[:, 1].max()) < 0.01


def test_motion_is_exact_for_a_straight_line():
    x = motion(np.array([1.0, 2.0, 0.3, 0.0, 0.0]), (10.0, 0.5, 0.0), 0.1)
    c, s = math.cos(0.3), math.sin(0.3)
    np.testing.assert_allclose(x[:3], [1.0 + (10 * c - 0.5 * s) * 0.1, 2.0 + (10 * s + 0.5 * c) * 0.1, 0.3])


def test_pose_on_the_plant_dlc_is_within_what_the_gnss_allows():
    est = [{"id": "speed", "name": "kalman_speed"},
           {"id": "pose", "name": "controllers.estimators.pose:PoseEstimator", "inputs": {"vx": "speed.vx"}}]
    res = vehsim.run(vehsim.load_scenario(SCENARIOS_DIR / "dlc_72_mu0p3.toml",
                                          **{"output.rrd": False, "estimators": est}))
    assert res.status == "ok", res.failure
    t = res["t"]
    tick = np.flatnonzero((np.abs(t / 0.01 - np.round(t / 0.01)) < 1e-6) & (res["est.pose.valid"] > 0))
    assert tick.size > 800
    pos = np.hypot(res["est.pose.x"][tick] - res["x"][tick], res["est.pose.y"][tick] - res["y"][tick])
    head = np.degrees(np.abs(np.angle(np.exp(1j * (res["est.pose.psi"][tick] - res["yaw"][tick])))))
    rms = lambda e: float(np.sqrt(np.mean(e * e)))
    assert rms(pos) < 0.08 and pos.max() < 0.25, (rms(pos), pos.max())
    assert rms(head) < 0.3 and head.max() < 0.6, (rms(head), head.max())
    held = np.hypot(res["sensor.gnss_x"][tick] - res["x"][tick], res["sensor.gnss_y"][tick] - res["y"][tick])
    assert rms(held) > 10 * rms(pos)
    assert np.all(np.isfinite(res["est.pose.x_sigma"][tick]))
