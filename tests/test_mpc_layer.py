"""Seed 003's LTV-MPC path-following layer (controllers/path/mpc_layer.py) and its reference
sampling (controllers/path/preview.py).

References and tolerances:

* reference sampling against the analytic geometry: on a straight path (at 30 deg to world x)
  the car's lateral offset and heading error are the ones it was placed with (1e-9) and the
  reference is zero over the horizon; on a circle (R = 50 m, a polyline every 0.5 m, left
  turn) the car's station is R phi0 (5 mm: the chord), and the reference at an advance d is
  psi = d / R, Y = R (1 - cos(d / R)) in the local frame (1e-3 rad: the interpolated
  heading; 3 mm: the chords' sagitta ds^2 / 8R = 0.6 mm plus the station's error);
* closed loop on the plant (scenarios/dlc_72_mu0p8.toml: ISO 3888-1 course at 72 km/h on mu
  0.8, production sensors, the path follower as the driver whose steering the MPC replaces,
  the ECU's pose and speed estimates only): the MPC's path deviation (max and RMS over the
  coned length) is below the uncontrolled path follower's on the same scenario (measured,
  seed 1: max 0.213 vs 0.241 m, RMS 0.095 vs 0.109 m, no cone hit in either; deterministic,
  so a strict "below" is the claim), at least 99 % of the active steps solved (the rest
  fell back, status 1), and its solve time and iterations are recorded.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vehsim
from controllers.path.preview import PathTable, horizon_stations, local_pose, local_reference, nearest_station
from vehsim.paths import SCENARIOS_DIR


def test_straight_path_reference_is_zero_and_the_offset_is_the_placed_one():
    th = math.radians(30.0)
    s = np.arange(0.0, 200.0, 0.5)
    table = PathTable.from_points(np.c_[10.0 + s * math.cos(th), -5.0 + s * math.sin(th)])
    # the car 40 m along, 0.7 m to the left, heading 3 deg left of the path
    x = 10.0 + 40.0 * math.cos(th) - 0.7 * math.sin(th)
    y = -5.0 + 40.0 * math.sin(th) + 0.7 * math.cos(th)
    s0, _ = nearest_station(table, x, y)
    X, Y, psi_l = local_pose(table, s0, x, y, th + math.radians(3.0))
    assert s0 == pytest.approx(40.0, abs=1e-9) and X == pytest.approx(0.0, abs=1e-9)
    assert Y == pytest.approx(0.7, abs=1e-9) and psi_l == pytest.approx(math.radians(3.0), abs=1e-9)
    psi_ref, y_ref = local_reference(table, s0, horizon_stations(s0, 20.0, 0.05, 25))
    np.testing.assert_allclose(psi_ref, 0.0, atol=1e-9)
    np.testing.assert_allclose(y_ref, 0.0, atol=1e-9)
    # beyond the end the path runs straight on
    psi_ref, y_ref = local_reference(table, 190.0, np.array([210.0, 230.0]))
    np.testing.assert_allclose(np.r_[psi_ref, y_ref], 0.0, atol=1e-9)


def test_circle_reference_is_the_analytic_arc():
    radius, ds = 50.0, 0.5
    phi = np.arange(0.0, 2.0, ds / radius)
    table = PathTable.from_points(np.c_[radius * np.sin(phi), radius * (1.0 - np.cos(phi))])
    phi0, inward = 0.6, 0.4                             # the car 0.4 m inside the circle
    x, y = (radius - inward) * math.sin(phi0), radius - (radius - inward) * math.cos(phi0)
    s0, _ = nearest_station(table, x, y)
    assert s0 == pytest.approx(radius * phi0, abs=5e-3)
    _, Y, psi_l = local_pose(table, s0, x, y, phi0)
    assert Y == pytest.approx(inward, abs=3e-3) and psi_l == pytest.approx(0.0, abs=1e-3)
    stations = horizon_stations(s0, 20.0, 0.05, 25)
    d = stations - s0
    psi_ref, y_ref = local_reference(table, s0, stations)
    np.testing.assert_allclose(psi_ref, d / radius, atol=1e-3)
    np.testing.assert_allclose(y_ref, radius * (1.0 - np.cos(d / radius)), atol=3e-3)


STACK = {
    "estimators": [{"id": "speed", "name": "kalman_speed"},
                   {"id": "pose", "name": "controllers.estimators.pose:PoseEstimator", "inputs": {"vx": "speed.vx"}}],
    "controllers": [{"id": "mpc", "name": "controllers.path.mpc_layer:LtvMpcPath",
                     "inputs": {"x": "pose.x", "y": "pose.y", "psi": "pose.psi", "vx": "speed.vx",
                                "beta": "pose.gnss_beta"}},
                    {"id": "allocation", "name": "controllers.allocation.fault_tolerant:FaultTolerantAllocation"}],
    "controller": None,
}


def _run(**overrides):
    res = vehsim.run(vehsim.load_scenario(SCENARIOS_DIR / "dlc_72_mu0p8.toml", **{"output.rrd": False, **overrides}))
    assert res.status == "ok", res.failure
    return res, {k: v["value"] for k, v in res.metrics["metrics"].items() if isinstance(v, dict) and "value" in v}


def test_mpc_follows_the_dlc_closer_than_the_path_follower_and_records_its_solver():
    _, base = _run()
    res, mpc = _run(**STACK)
    assert mpc["path_deviation_max"] < base["path_deviation_max"], (mpc["path_deviation_max"], base["path_deviation_max"])
    assert mpc["path_deviation_rms"] < base["path_deviation_rms"], (mpc["path_deviation_rms"], base["path_deviation_rms"])
    t, status = res["t"], res["ctrl.mpc.status"]
    active = t > 0.5                                     # after the first GNSS fix
    assert set(np.unique(status[active])) <= {0.0, 1.0}
    assert np.mean(status[active] == 0.0) > 0.99
    assert np.all(res["ecu.mpc.compute_us"][active] > 0.0) and np.all(res["ctrl.mpc.iterations"][active] >= 1)
    for name in ("lateral_error", "heading_error", "preview_lateral", "preview_heading"):
        assert np.all(np.isfinite(res[f"ctrl.mpc.{name}"][active]))
    assert res.units["ecu.mpc.compute_us"] == "us"


def test_sliding_mode_layer_adds_its_moment_to_a_chassis_demand_upstream():
    """MPC -> SMC composes: with a ChassisDemand upstream the SMC takes its steer_front and
    fx, adds its own moment to the upstream mz, passes the brake; the moment equals the one
    it computes for the equivalent DriverDemand (same steer and torque), to 1e-9."""
    from controllers.yaw.fosmc import SlidingModeYaw
    from vehsim.ecu_api import ChassisDemand, DriverDemand, Inputs, PluginContext
    cal = vehsim.load_scenario(SCENARIOS_DIR / "dlc_72_mu0p3.toml").calibration
    inputs = Inputs(np.array([20.0, 0.01, 3000.0, 2500.0]), {"vx": 0, "beta": 1, "fy_front": 2, "fy_rear": 3})
    frame = _frame(0.1)
    r, ratio = cal.vehicle.wheel.rolling_radius, cal.vehicle.steering.ratio
    out = {}
    for kind, upstream in (("chassis", ChassisDemand(fx=1000.0, mz=50.0, steer_front=0.02, brake_pressure=3.0)),
                           ("driver", DriverDemand(steering_wheel_angle=0.02 * ratio, torque=1000.0 * r,
                                                   brake_pressure=3.0))):
        smc = SlidingModeYaw()
        smc.reset(PluginContext(cal, 0.01, 1))
        out[kind] = smc.update(0.1, frame, inputs, upstream, None)[0]
    c, d = out["chassis"], out["driver"]
    assert c.steer_front == pytest.approx(0.02) and c.fx == pytest.approx(1000.0) and c.brake_pressure == 3.0
    assert d.mz != 0.0 and c.mz == pytest.approx(50.0 + d.mz, abs=1e-9)


def _frame(yaw_rate: float):
    from vehsim.ecu_api import SensorFrame
    z4 = np.zeros(4)
    return SensorFrame(t=0.1, accel=np.zeros(3), gyro=np.array([0.0, 0.0, yaw_rate]), wheel_speed=z4,
                       wheel_accel=z4, steer=z4, steering_wheel_angle=0.0, motor_torque=z4, brake_pressure=z4)
