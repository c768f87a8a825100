"""Seed 001's fuzzy direct yaw-moment controller (controllers/yaw/fuzzy_dyc.py) and the N-term
fuzzy partitions it is built on (controllers/common/fuzzy.py).

References and tolerances:
* The 7 x 7 rule surface (the exact bilinear tabulation) against simpful's own inference at
  random points inside and beyond the universe: equal to 1e-9 of the output range. The
  surface is odd, F(-e, -de) = -F(e, de), to 1e-12; zero at zero to 1e-15; non-increasing in e
  along de = 0 and strictly decreasing on (-1, 1) (the designed table, -sat(i + j)).
* The seven-term partition's memberships against simpful's fuzzy sets (1e-12) and summing to 1.
* The plug-in on synthetic sensor frames: the logged reference equals seed 001 eq 12
  computed by hand, r_d = vx delta / (L + K vx^2), K = BicycleModel.understeer_gradient of
  the ECU calibration, to 1e-12 relative; Mz < 0 when the gyro's yaw rate is above it and
  > 0 below; Fx = driver torque / rolling radius, the front steer angle (steering-wheel angle /
  ratio) and the brake pressure pass through exactly; the filtered error rate of a ramp
  converges to the ramp's slope (1e-6); friction_bound caps the reference at 0.85 mu g / vx.
* Closed loop (scenarios/lane_change.toml against scenarios/lane_change_fuzzy.toml, the seed's
  3 m lane change at 60 km/h on snow with dry-road steering): the controlled car's final
  lateral offset misses 3 m by at most half of what the uncontrolled car misses (measured:
  2.48 m without, 2.96 m with control, misses 0.52 m and 0.04 m: ratio 0.085).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS, plugin_context
from controllers.common.bicycle import BicycleModel
from controllers.common.fuzzy import SEVEN_TERMS, Partition, RuleSurface, infer, simpful_system
from controllers.yaw.fuzzy_dyc import FuzzyDyc, FuzzyDycOptions, dyc_design, pd_table
from vehsim.ecu_api import GRAVITY, DriverDemand, Inputs, SensorFrame

DESIGN = dyc_design()
SURFACE = RuleSurface(DESIGN)


def test_seven_term_partition_is_ruspini_and_matches_simpful():
    part = Partition.symmetric("E")
    assert part.terms == SEVEN_TERMS and part.breakpoints[3] == 0.0
    assert part.breakpoints == tuple(-b for b in reversed(part.breakpoints))     # exactly symmetric
    sets = part.fuzzy_sets()
    for x in np.linspace(-2.0, 2.0, 161):
        grades = part.memberships(float(x))
        assert sum(grades) == pytest.approx(1.0, abs=1e-12) and sum(g > 0 for g in grades) <= 2
        np.testing.assert_allclose(grades, [s.get_value(float(x)) for s in sets], atol=1e-12)


def test_three_term_partitions_keep_their_api_and_fast_paths_agree():
    """The speed estimator's three-term systems: scalar() and pairs() equal __call__ (1e-14 of
    the output range: the same bilinear interpolation, summed in another order)."""
    from controllers.estimators.speed.fuzzy import FuzzySpeedOptions, designs

    rng = np.random.default_rng(4)
    for design in designs(FuzzySpeedOptions()):
        s = RuleSurface(design)
        xs, ys = rng.uniform(0, s.x[-1] * 1.2, 200), rng.uniform(0, s.y[-1] * 1.2, 200)
        ref = np.array([float(s(x, y)) for x, y in zip(xs, ys)])
        tol = 1e-14 * float(np.ptp(design.value_table()))
        np.testing.assert_allclose([s.scalar(x, y) for x, y in zip(xs, ys)], ref, rtol=0, atol=tol)
        np.testing.assert_allclose(s.pairs(xs, ys), ref, rtol=0, atol=tol)


def test_dyc_surface_equals_simpful():
    fs = simpful_system(DESIGN)
    rng = np.random.default_rng(7)
    pts = rng.uniform(-2.5, 2.5, (300, 2))
    diff = [abs(SURFACE.scalar(e, de) - infer(fs, DESIGN, e, de)) for e, de in pts]
    assert max(diff) < 1e-9 * 2.0, max(diff)                     # output range [-1, 1]


def test_dyc_table_and_surface_are_odd_monotone_and_zero_at_zero():
    table = DESIGN.value_table()
    np.testing.assert_array_equal(table, -table[::-1, ::-1])   # the table itself is odd
    assert SURFACE.scalar(0.0, 0.0) == pytest.approx(0.0, abs=1e-15)
    rng = np.random.default_rng(11)
    for e, de in rng.uniform(-2.5, 2.5, (300, 2)):
        assert SURFACE.scalar(-e, -de) == pytest.approx(-SURFACE.scalar(e, de), abs=1e-12)
    e = np.linspace(-2.0, 2.0, 401)
    u = np.array([SURFACE.scalar(x, 0.0) for x in e])
    assert np.all(np.diff(u) <= 1e-15)
    inner = np.abs(e) < 1.0
    assert np.all(np.diff(u[inner]) < 0.0)
    assert u[0] == pytest.approx(1.0) and u[-1] == pytest.approx(-1.0)
    assert pd_table()[3][3] == "ZE" and pd_table()[6][0] == "ZE" and pd_table()[6][6] == "NB"


def _frame(yaw_rate: float, swa: float) -> SensorFrame:
    return SensorFrame(t=0.0, accel=np.array([0.0, 0.0, 9.81]), gyro=np.array([0.0, 0.0, yaw_rate]),
                       wheel_speed=np.full(4, 60.0), wheel_accel=np.zeros(4), steer=np.zeros(4),
                       steering_wheel_angle=swa, motor_torque=np.zeros(4), brake_pressure=np.zeros(4))


def _dyc(options=FuzzyDycOptions(), road_mu=None):
    ctx = plugin_context("seed000_ev", road_mu=road_mu)
    dyc = FuzzyDyc(options)
    dyc.reset(ctx)
    return dyc, ctx


@pytest.mark.parametrize("vx, swa", [(16.7, 0.6), (25.0, -0.3), (8.0, 1.2)])
def test_reference_is_eq12_and_the_moment_opposes_the_error(vx, swa):
    dyc, ctx = _dyc()
    v = ctx.vehicle
    bike = BicycleModel.from_calibration(ctx.calibration)
    delta = swa / v.steering.ratio
    r_d = vx * delta / (bike.wheelbase + bike.understeer_gradient * vx * vx)     # eq 12 by hand
    inputs = Inputs(np.array([vx]), {"vx": 0})
    up = DriverDemand(steering_wheel_angle=swa, torque=300.0, brake_pressure=7.0)
    for offset, sign in ((0.08, -1.0), (-0.08, 1.0)):        # above the reference: clockwise
        dyc.reset(ctx)
        out, log = dyc.update(0.0, _frame(r_d + offset, swa), inputs, up, up)
        assert log["yaw_rate_ref"] == pytest.approx(r_d, rel=1e-12)
        assert log["error"] == pytest.approx(offset, abs=1e-12)
        assert math.copysign(1.0, out.mz) == sign and abs(out.mz) > 100.0
        assert out.fx == 300.0 / v.wheel.rolling_radius and out.steer_front == delta
        assert out.brake_pressure == 7.0 and out.steer_rear == 0.0
    dyc.reset(ctx)
    out, log = dyc.update(0.0, _frame(r_d, swa), inputs, up, up)
    assert abs(out.mz) < 1e-9                                 # on the reference: no moment


def test_error_rate_is_the_filtered_difference():
    """A ramp error e = s t: the filtered difference converges to s."""
    dyc, ctx = _dyc()
    inputs = Inputs(np.array([20.0]), {"vx": 0})
    up = DriverDemand()
    slope = 0.4
    for k in range(300):
        _, log = dyc.update(k * ctx.period, _frame(slope * k * ctx.period, 0.0), inputs, up, up)
    assert log["error_rate"] == pytest.approx(slope, rel=1e-6)


def test_friction_bound_caps_the_reference_and_the_moment_fades_at_low_speed():
    dyc, ctx = _dyc(FuzzyDycOptions(friction_bound=True), road_mu=0.3)
    vx, swa = 20.0, 2.0                      # eq 12 alone asks for far more than snow allows
    inputs = Inputs(np.array([vx]), {"vx": 0})
    _, log = dyc.update(0.0, _frame(0.0, swa), inputs, DriverDemand(swa), DriverDemand(swa))
    assert log["yaw_rate_ref"] == pytest.approx(0.85 * 0.3 * GRAVITY / vx, rel=1e-12)
    dyc, ctx = _dyc()
    slow = Inputs(np.array([0.9]), {"vx": 0})                  # below min_speed / 2 = 1 m/s
    out, _ = dyc.update(0.0, _frame(0.5, 0.0), slow, DriverDemand(), DriverDemand())
    assert out.mz == 0.0


# ---- closed loop -------------------------------------------------------------------------

QUIET = {"output.rrd": False, "output.parquet": False}


def test_lane_change_on_snow_gets_closer_to_3_m_with_the_dyc():
    """Seed 001 Fig. 12: with the controller the car reaches the 3 m; without it, not. The
    controlled miss |offset - 3| must be at most half the uncontrolled one (measured 0.04 m
    against 0.52 m); the DYC must have acted (|Mz| above 500 N m at some time)."""
    unc = vehsim.run(vehsim.load_scenario(SCENARIOS / "lane_change.toml", **QUIET))
    ctl = vehsim.run(vehsim.load_scenario(SCENARIOS / "lane_change_fuzzy.toml", **QUIET))
    assert unc.status == "ok" and ctl.status == "ok"
    off_u = unc.metrics["metrics"]["lane_change_lateral_offset"]["value"]
    off_c = ctl.metrics["metrics"]["lane_change_lateral_offset"]["value"]
    assert abs(off_c - 3.0) <= 0.5 * abs(off_u - 3.0), (off_u, off_c)
    assert np.max(np.abs(ctl["ctrl.dyc.mz"])) > 500.0
