"""Validation: ISO 4138 understeer gradient of the plant vs the quasi-static two-track model.

Reference: vehsim.linear.quasi_static_understeer_gradient (the two-track car with load
transfer, drive slip and the tyres' zero-slip forces, on the same circle and speed ramp),
tolerance 10 %; the static-load bicycle model is shown to be outside that band.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim.linear import bicycle_model, quasi_static_understeer_gradient

QUIET = {"output.rrd": False, "output.parquet": False}


def test_iso4138_circle_understeer_gradient_vs_two_track_model():
    """scenarios/iso4138_circle.toml (R = 100 m, speed ramp 1 km/h/s, path follower), with
    tyre camber off and the fit over 0.5 <= |ay| <= 2 m/s^2 (25-51 km/h). Reference: the
    quasi-static two-track car (vehsim.linear.quasi_static_understeer_gradient) on the same
    circle with the same ramp (ax = 0.278 m/s^2, yaw acceleration ax / R), fitted the same
    way: 1.00 deg/g. The measured gradient must be within 10 % of it; measured 1.05 deg/g
    (+5 %). The linear bicycle model (0.87 deg/g, static loads, no drive force) is 13 %
    below that reference and would fail this: the ramp's tractive force (m ax + drag +
    rolling resistance) moves about 70 N from the front axle to the lightly loaded,
    load-sensitive rear tyres (+8 % of K), lateral load transfer with the tyres' zero-slip
    forces and moments (+3 %), rolling-resistance Fx differences (+2 %), drive slip (-1 %).
    The residual +5 % is the path follower's weaving (R between 90 and 112 m, 5-95 %),
    which the fit sees as scatter (R^2 0.72). The path follower holds the circle within
    0.35 m; the fit is a clean line (R^2 > 0.6 with production sensors)."""
    sc = vehsim.load_scenario(SCENARIOS / "iso4138_circle.toml", **QUIET,
                              **{"plant.tyre_camber": False, "manoeuvre.ay_max": 2.0,
                                 "duration": 40.0})
    res = vehsim.run(sc)
    mm = res.metrics["metrics"]
    ramp = sc.file.driver.options["speed_ramp_kph_s"] / 3.6  # m/s^2
    ref = quasi_static_understeer_gradient(sc.vehicle, sc.tyre, radius=100.0, ay_range=(0.5, 2.0),
                                           ax=ramp)
    bike = bicycle_model(sc.vehicle, sc.tyre, aligning=True)
    u = mm["understeer_gradient"]["value"]
    assert res.ok and u > 0
    assert u == pytest.approx(ref, rel=0.10)
    assert bike.understeer_gradient != pytest.approx(ref, rel=0.10)  # the test can tell
    assert mm["understeer_gradient_deg_per_g"]["value"] == pytest.approx(
        math.degrees(u) * 9.81, rel=1e-9)
    assert mm["understeer_fit_r_squared"]["value"] > 0.6
    r = np.hypot(res["x"] - 20.0, res["y"] - 100.0)[res["x"] > 20.0]
    assert np.abs(r - 100.0).max() < 0.35


def test_vehicle_info_reports_the_two_track_gradient():
    """`vehsim info` gives both understeer gradients: the static-load bicycle model's and the
    quasi-static two-track model's at 80 km/h (0.5-2 m/s^2). For seed000_ev the second is
    about 12 % larger (load transfer onto load-sensitive rear tyres, unequal Fx; see
    vehsim.linear): between 5 and 20 % larger here."""
    from vehsim.linear import vehicle_info

    sc = vehsim.load_scenario(SCENARIOS / "step_steer.toml")
    info = vehicle_info(sc.vehicle, sc.tyre)
    bike, two_track = info["understeer_gradient_deg_per_g"], info["understeer_gradient_80kph_two_track_deg_per_g"]
    assert two_track == pytest.approx(math.degrees(quasi_static_understeer_gradient(
        sc.vehicle, sc.tyre, speed=80.0 / 3.6)) * 9.81, rel=1e-9)
    assert 1.05 * bike < two_track < 1.20 * bike
