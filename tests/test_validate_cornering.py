"""Validation: steady-state cornering in the linear range against the linear bicycle model.

Reference: the linear single-track model (vehsim.linear.BicycleModel) built independently
from the same vehicle data (mass, yaw inertia, lf, lr) and the tyre's cornering stiffness and
pneumatic trail at the static loads: steady yaw-rate gain r / delta = vx / (L + K vx^2),
K = (m / L') ((lr + t_r) / C_f - (lf - t_f) / C_r).

The bicycle model has no roll and no camber, so the 14-DOF car runs with
``plant.tyre_camber = false`` (tyres see zero inclination; roll, load transfer, suspension and
tyre nonlinearity stay). Tolerances (issue 2): yaw-rate gain within 5 %; ay within 2 % of
vx * yaw_rate. Measured: -1.1 %, -2.0 % and -3.1 % at 60, 80 and 100 km/h; with camber on
the car understeers more (roll camber of a vertical-slide suspension), reported in
test_roll_camber_adds_understeer.

Why the plant's gain is below the bicycle model's (its K is about +9 % at 80 km/h): not a
bug but physics the bicycle model leaves out, each measured with recorded loads and slips
(longitudinal load transfer of the tractive force +4.5 % of K, lateral load transfer +3 %,
rolling-resistance Fx differences at equal torques +2.4 %, drive slip -1.2 %; see
vehsim/linear.py). Second reference: the quasi-static two-track model
(vehsim.linear.steady_cornering) at the plant's speed, ax and ay, which has that physics:
the understeer angle delta - L r / vx within 1.5 % and the yaw-rate gain within 0.3 %
(measured +0.2 / +0.3 / +0.4 % and -0.03 / -0.06 / -0.12 % at 60 / 80 / 100 km/h).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim.linear import bicycle_model, steady_cornering

TARGET_AY = 1.3  # m/s^2, inside |ay| <= 1.5


def _steady_circle(kph: float, camber: bool = False):
    base = vehsim.load_scenario(SCENARIOS / "step_steer.toml")
    bike = bicycle_model(base.vehicle, base.tyre, aligning=True)
    vx = kph / 3.6
    delta = TARGET_AY / vx**2 * (bike.wheelbase + bike.understeer_gradient * vx**2)
    swa_deg = math.degrees(delta * base.vehicle.steering.ratio)
    sc = vehsim.load_scenario(SCENARIOS / "step_steer.toml", speed_kph=kph, duration=7.0, **{
        "driver.options.speed_kph": kph, "driver.options.steer.amplitude": swa_deg,
        "sensors.preset": "ideal", "plant.tyre_camber": camber, "output.rrd": False})
    res = vehsim.run(sc)
    assert res.ok, res.failure
    last = slice(-1000, None)  # the last second, long after the step at 1 s
    c = {k: v[last] for k, v in res.channels.items()}
    steer = 0.5 * (c["steer_fl"] + c["steer_fr"]).mean()
    gain = c["yaw_rate"].mean() / steer
    return bike, c, gain


@pytest.mark.parametrize("kph", [60.0, 80.0, 100.0])
def test_yaw_rate_gain_matches_bicycle_model(kph):
    bike, c, gain = _steady_circle(kph)
    ay = c["ay"].mean()
    assert abs(ay) <= 1.5
    assert np.ptp(c["yaw_rate"]) < 0.01 * abs(c["yaw_rate"].mean())  # it is steady
    assert gain == pytest.approx(bike.yaw_rate_gain(c["vx"].mean()), rel=0.05)
    assert ay == pytest.approx((c["vx"] * c["yaw_rate"]).mean(), rel=0.02)


@pytest.mark.parametrize("kph", [60.0, 80.0, 100.0])
def test_yaw_rate_gain_matches_quasi_static_two_track(kph):
    """The plant's steady state against the quasi-static two-track reference at the same
    operating point (mean vx, ay and ax of the last second: the speed hold still accelerates
    the car by about 0.03 m/s^2): understeer angle within 1.5 %, yaw-rate gain within 0.3 %
    (the bicycle model's gain is 1-3 % off, outside this); wheel loads within 5 N
    (measured: understeer angle 0.05-0.26 %, gain 0.005-0.07 %, loads 1.0 N)."""
    bike, c, gain = _steady_circle(kph)
    sc = vehsim.load_scenario(SCENARIOS / "step_steer.toml")
    vx, ay = c["vx"].mean(), c["ay"].mean()
    ref = steady_cornering(sc.vehicle, sc.tyre, vx, ay, ax=c["ax"].mean())
    steer = 0.5 * (c["steer_fl"] + c["steer_fr"]).mean()
    u = steer - math.atan(bike.wheelbase * c["yaw_rate"].mean() / vx)
    assert u == pytest.approx(ref.understeer_angle, rel=0.015)
    assert gain == pytest.approx(ref.yaw_rate / ref.delta, rel=0.003)
    fz = np.array([c[f"fz_{w}"].mean() for w in ("fl", "fr", "rl", "rr")])
    assert np.abs(fz - ref.fz).max() < 5.0


def test_roll_camber_adds_understeer():
    """With camber on, body roll tilts the wheels outwards and camber thrust opposes the turn:
    the yaw gain drops below the camber-free car's, by more than 0.5 % and less than 10 %."""
    _, _, free = _steady_circle(80.0, camber=False)
    _, _, rolled = _steady_circle(80.0, camber=True)
    assert 0.90 < rolled / free < 0.995
