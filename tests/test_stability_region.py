"""Seed 000 eq 32: the stability region from the ECU model's phase portraits, and its table.

References and tolerances:

* the table at its grid points equals the direct computation (``band_at``) exactly (1e-12);
* off the grid the interpolated band classifies the direct portrait's states (stable:
  reaches the node, from ``settles``) like the directly computed band does for >= 90 % of
  them, and is right about >= 85 % of them (measured on seed000_ev: 96-99 % agreement,
  92-99 % right);
* independent states (random, not the portrait's grid) inside the band settle, >= 90 %;
  states beyond its upper line by 0.3 rad/s settle far less often;
* symmetry: the model is odd in (beta, r, delta), so A(-delta) = A(delta), B1(-delta) =
  -B2(delta); and the on-line scalar lookup equals the array lookup to 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import plugin_context
from controllers.yaw.stability_region import (BETA_FIT, LateralModel, band_at, fit_band, portrait, settles,
                                              stability_table)

CAL = plugin_context("seed000_ev").calibration
MODEL = LateralModel.from_calibration(CAL)
GRID = {"vx": np.array([20.0, 25.0]), "delta": np.radians([1.0, 2.0]), "mu": np.array([0.5, 0.8])}
OFF_GRID = [(22.5, math.radians(1.5), 0.65), (21.0, math.radians(1.2), 0.7), (24.0, math.radians(1.8), 0.55)]


@pytest.fixture(scope="module")
def table():
    return stability_table(MODEL, GRID)


def test_table_equals_direct_computation_at_grid_points(table):
    for v in GRID["vx"]:
        for d in GRID["delta"]:
            for mu in GRID["mu"]:
                band = band_at(MODEL, v, d, mu)
                got = [x.item() for x in table.lookup(v, d, mu)]
                np.testing.assert_allclose(got, [band.slope, band.lower, band.upper], rtol=0, atol=1e-12)
                np.testing.assert_allclose(table.band(v, d, mu), got, rtol=0, atol=1e-12)


@pytest.mark.parametrize("query", OFF_GRID)
def test_interpolated_band_classifies_like_the_direct_one(table, query):
    p = portrait(MODEL, *query)
    direct = fit_band(p)
    a, b1, b2 = table.band(*query)
    use = np.abs(p.initial[:, 0]) <= BETA_FIT
    beta, rate, stable = p.initial[use, 0], p.beta_rate[use], p.stable[use]
    in_direct = direct.contains(beta, rate)
    s = a * beta + rate
    in_table = (s >= b1) & (s <= b2)
    assert np.mean(in_table == in_direct) >= 0.90
    assert np.mean(in_table == stable) >= 0.85


def test_states_inside_the_band_settle_and_beyond_it_do_not():
    vx, delta, mu = OFF_GRID[0]
    band = band_at(MODEL, vx, delta, mu)
    rng = np.random.default_rng(0)
    beta, r = rng.uniform(-BETA_FIT, BETA_FIT, 3000), rng.uniform(-1.0, 1.0, 3000)
    x0 = np.stack([beta, r], axis=-1)
    rate = MODEL.derivatives(x0, delta, vx, mu)[:, 0]
    s = band.slope * beta + rate
    inside, beyond = band.contains(beta, rate), s > band.upper + 0.3
    assert inside.sum() > 200 and beyond.sum() > 200
    ok = settles(MODEL, x0, vx, delta, mu)
    assert ok[inside].mean() >= 0.90
    assert ok[beyond].mean() < 0.5 * ok[inside].mean()


def test_negative_steer_mirrors_positive(table):
    for v, d, mu in [(20.0, math.radians(1.0), 0.5), (25.0, math.radians(2.0), 0.8)]:
        a, b1, b2 = table.band(v, d, mu)
        a_m, b1_m, b2_m = table.band(v, -d, mu)
        assert a_m == pytest.approx(a, abs=1e-12)
        assert (b1_m, b2_m) == pytest.approx((-b2, -b1), abs=1e-12)


def test_three_step_records_the_excursion_from_the_table(table, monkeypatch):
    """The plug-in looks the band up at (vx, delta_f, mu) and records how far A beta + beta_dot
    lies outside it (eq 32), beta_dot its filtered rate of the sideslip estimate."""
    from controllers.yaw import stability_region
    from controllers.yaw.three_step import ThreeStepYaw
    from vehsim.ecu_api import DriverDemand, Inputs, SensorFrame

    monkeypatch.setitem(stability_region._TABLES, stability_region.calibration_key(CAL), table)
    ctx = plugin_context("seed000_ev", road_mu=0.65)
    layer = ThreeStepYaw()
    layer.reset(ctx)
    swa = math.radians(1.5) * ctx.vehicle.steering.ratio
    demand = DriverDemand(steering_wheel_angle=swa)
    frame = SensorFrame(t=0.0, accel=np.array([0.0, 3.0, 9.81]), gyro=np.array([0.0, 0.0, 0.15]),
                        wheel_speed=np.full(4, 70.0), wheel_accel=np.zeros(4), steer=np.zeros(4),
                        steering_wheel_angle=swa, motor_torque=np.zeros(4), brake_pressure=np.zeros(4))
    a, b1, b2 = table.band(22.5, math.radians(1.5), 0.65)
    for beta in (0.0, 0.3):         # the first update has no rate yet: s = A beta
        layer.reset(ctx)
        _, log = layer.update(0.0, frame, Inputs(np.array([22.5, beta]), {"vx": 0, "beta": 1}), demand, demand)
        assert log["region_excess"] == pytest.approx(max(a * beta - b2, b1 - a * beta, 0.0), abs=1e-12)
    assert log["region_excess"] > 0.0
