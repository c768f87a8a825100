"""ABS and traction control on the 14-DOF plant against the friction-limited bounds of the
plant's own tyre (vehsim.reference.traction_limits, tested in test_validate_traction_limits.py).

References and tolerances (measured figures in brackets; the bounds have margin):
* Full braking from 100 km/h on dry asphalt, seed000_ev (scenarios/abs_braking_100*.toml):
  the ideal stop v^2 / (2 mu_peak g) with the tyre's peak friction at the static loads
  (35.7 m). Slip-target ABS within 10 % of it [37.2 m, 1.04 x]; the threshold ABS within
  20 % [40.4 m, 1.13 x]; the locked car at least 30 % longer [54.9 m, 1.54 x]; no controller
  beats the ideal by more than 3 % (the bound neglects the load transfer's and the aero's
  small help). Steering stays: the locked car's heading does not follow a steer input
  (tested in the study), here the ABS keeps every wheel above -0.5 slip while faster than 5 m/s.
* The launch on ice (scenarios/launch_ice*.toml, 8 s): the friction-limited launch's mean
  acceleration to 50 km/h times 8 s (7.48 m/s; on ice it accelerates almost uniformly) bounds
  every car from above (within 2 %); slip control on the slip-rate estimate reaches at least
  80 % of it [6.47 m/s, 0.86], the uncontrolled car at most 60 % [4.08 m/s, 0.54].
"""

from __future__ import annotations

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim.paths import resolve_tyre
from vehsim.reference import traction_limits as tl
from vehsim.tyre.magic_formula import MagicFormulaTyre
from vehsim.vehicle import load_vehicle

VEHICLE = load_vehicle("seed000_ev")
TYRE = MagicFormulaTyre.from_tir(resolve_tyre(VEHICLE.wheel.tyre, VEHICLE.source))
WHEELS = ("fl", "fr", "rl", "rr")


def _run(name: str, **overrides):
    res = vehsim.run(vehsim.load_scenario(SCENARIOS / f"{name}.toml", **{"output.rrd": False} | overrides))
    assert res.status == "ok", res.failure
    return res


@pytest.fixture(scope="module")
def stops():
    return {name: _run(name) for name in ("abs_braking_100", "abs_braking_100_threshold", "abs_braking_100_locked")}


def test_abs_stopping_distance_against_the_ideal_stop(stops):
    ideal = tl.ideal_stopping_distance(100.0 / 3.6, tl.braking_peak_friction(VEHICLE, TYRE, 1.0))
    ratio = {k: r.metrics["metrics"]["stopping_distance"]["value"] / ideal for k, r in stops.items()}
    assert 0.97 <= ratio["abs_braking_100"] <= 1.10, ratio
    assert 0.97 <= ratio["abs_braking_100_threshold"] <= 1.20, ratio
    assert ratio["abs_braking_100_locked"] >= 1.30, ratio


def test_abs_keeps_the_wheels_rolling_at_speed(stops):
    for name in ("abs_braking_100", "abs_braking_100_threshold"):
        r = stops[name]
        fast = (r["speed"] > 5.0) & (r["t"] > 0.8)
        worst = min(float(np.min(r[f"kappa_{w}"][fast])) for w in WHEELS)
        assert worst > -0.5, (name, worst)
    locked = stops["abs_braking_100_locked"]
    assert min(float(np.min(locked[f"kappa_{w}"])) for w in WHEELS) < -0.95


def test_launch_on_ice_against_the_friction_limited_launch():
    duration = 8.0
    bound = tl.friction_limited_launch(VEHICLE, TYRE, 0.1, target=50.0 / 3.6)
    v_bound = bound.mean_acceleration * duration          # the bound accelerates almost uniformly on ice
    speed = {name: float(_run(name, duration=duration)["speed"][-1]) for name in ("launch_ice", "launch_ice_slip")}
    assert max(speed.values()) <= 1.02 * v_bound, (speed, v_bound)
    assert speed["launch_ice_slip"] >= 0.80 * v_bound, (speed, v_bound)
    assert speed["launch_ice"] <= 0.60 * v_bound, (speed, v_bound)
