"""The GNSS-aided kinematic sideslip estimator against the plant's true sideslip.

Reference: the 14-DOF plant's sideslip at the CG (channel ``beta``). Case: seed 003's M4 loss
on the mu 0.3 double lane change, uncontrolled, to 7 s (the car is sliding at 0.2 rad by then;
after 7 s it spins), production sensors, with the GNSS latency raised from 0.05 to 0.15 s so
that the delayed-fix replay is exercised. Tolerances: RMS error below 0.004 rad and peak below
0.015 rad. A fix at 10 Hz measures the lateral velocity to sqrt(0.05^2 + (20 x 0.005)^2) =
0.11 m/s, 0.0056 rad at 20 m/s, and the filter averages several; between fixes the integrated
ay drifts by under 0.002 rad. The tyre-force EKF on the same run is off by 0.3 rad and more
once the car slides (said here to show what the estimator is for, asserted below as > 0.1).

The ECU's tyre model at the kinematic sideslip (``model_axle_forces``) against the plant's
axle lateral forces on the same run: RMS below 300 N per axle, 12 % of an axle's grip mu Fz at
mu 0.3 (measured 226 N front, 181 N rear: the pure-lateral model misses what the driven wheels'
longitudinal slip takes and the load transfer's dynamics).
"""

from __future__ import annotations

import numpy as np

import vehsim
from vehsim.paths import SCENARIOS_DIR

STACK = {"estimators": [
    {"id": "speed", "name": "kalman_speed", "options": {"use_gnss": False}},
    {"id": "kin", "name": "kinematic_sideslip", "inputs": {"vx": "speed.vx"}},
    {"id": "forces", "name": "model_axle_forces", "inputs": {"vx": "speed.vx", "beta": "kin.beta"}},
    {"id": "ekf", "name": "ekf_tyre_forces", "inputs": {"vx": "speed.vx"},
     "options": {"rate_hz": 100.0, "q_yaw_rate": 1e-4, "stiffness_walk": 0.2, "model": "planar"}}]}


def test_sideslip_through_a_slide_after_a_motor_loss():
    scenario = vehsim.load_scenario(SCENARIOS_DIR / "dlc_mu0p3_fault_m4.toml", duration=7.0,
                                    **{"sensors.gnss.latency": 0.15, "ecu.road_mu": 0.3}, **STACK)
    res = vehsim.run(scenario)
    assert res.status == "ok"
    truth = res["beta"]
    assert np.max(np.abs(truth)) > 0.15          # the case slides: a real test of the estimator
    err = res["est.kin.beta"] - truth
    assert np.sqrt(np.mean(err ** 2)) < 0.004
    assert np.max(np.abs(err)) < 0.015
    assert np.max(np.abs(res["est.ekf.beta"] - truth)) > 0.1
    # the tyre model at that sideslip (model_axle_forces) against the plant's axle forces
    for axle in ("front", "rear"):
        err = res[f"est.forces.fy_{axle}"] - res[f"fy_{axle}"]
        assert np.sqrt(np.mean(err ** 2)) < 300.0, axle
