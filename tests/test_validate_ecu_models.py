"""Validation of the ECU-side shared models (controllers/common) against independent references.

* Reference yaw rate and sideslip (seed 000 eqs 29-31, seed 003 eqs 6, 7, 9): their steady
  states against the bicycle model's steady state solved by linear algebra from its state
  matrices (A x + B delta = 0), to 1e-9 relative; the friction bounds against ay = vx r.
* Eq 5 wheel loads: total = m g, front/rear transfer = m ax h / l, left/right = m ay h / B
  (statics), to 1e-9.
* Wheel kinematics: cg_speed_from_wheels inverts wheel_ground_speed exactly; the eq 2.15 slip
  is bounded by 1.
* The fuzzy rule surface against simpful's own inference, at the grid points and at random
  points between and beyond them: equal to 1e-9 of the output range (bilinear is exact for
  Ruspini partitions, product AND and a complete rule table).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import plugin_context
from controllers.common.bicycle import BicycleModel
from controllers.common.planar import PlanarParams, wheel_loads
from controllers.common.reference import SideslipReference, YawReference
from controllers.common.wheel import cg_speed_from_wheels, slip_ratio, wheel_ground_speed
from vehsim.ecu_api import GRAVITY

CAL = plugin_context("seed000_ev").calibration
BIKE = BicycleModel.from_calibration(CAL)


@pytest.mark.parametrize("aligning", [False, True])
@pytest.mark.parametrize("vx", [5.0, 15.0, 30.0])
def test_references_equal_the_bicycle_models_steady_state(vx, aligning):
    """With and without the tyres' pneumatic trails (the aligning moments move the axle forces)."""
    bike = BicycleModel.from_calibration(CAL, aligning=aligning)
    assert (bike.trail_front > 0) == aligning
    a, b = bike.state_matrices(vx)
    delta = 0.01
    vy, r = np.linalg.solve(a, -b * delta)
    yaw, slip = YawReference.from_bicycle(bike), SideslipReference.from_bicycle(bike)
    assert float(yaw.steady_state(delta, vx)) == pytest.approx(r, rel=1e-9)
    assert float(slip.steady_state(delta, vx)) == pytest.approx(vy / vx, rel=1e-9)


def test_friction_bounds_cap_the_references():
    yaw = YawReference.from_bicycle(BIKE, margin=1.0)
    vx, mu = 30.0, 0.3
    # a large steer: bounded at r = mu g / vx, i.e. ay = vx r = mu g
    assert float(yaw(0.2, vx, mu)) * vx == pytest.approx(mu * GRAVITY, rel=1e-12)
    assert float(yaw(-0.2, vx, mu)) < 0
    slip = SideslipReference.from_bicycle(BIKE)
    bound = float(slip.limit(mu, vx))
    assert abs(float(slip(0.2, vx, mu))) == pytest.approx(bound, rel=1e-12)
    assert abs(float(slip(1e-4, vx, mu))) < bound          # small steer: the linear value


def test_eq5_loads_obey_statics():
    p = PlanarParams.from_calibration(CAL)
    ax, ay = -6.0, 3.0
    fz = wheel_loads(ax, ay, p)
    b = 0.5 * (p.track_front + p.track_rear)
    assert fz.sum() == pytest.approx(p.m * GRAVITY, rel=1e-12)
    static = wheel_loads(0.0, 0.0, p)
    assert (fz[:2].sum() - static[:2].sum()) == pytest.approx(-p.m * ax * p.h / p.wheelbase, rel=1e-9)
    assert (fz[[1, 3]].sum() - fz[[0, 2]].sum()) == pytest.approx(2 * p.m * ay * p.h / b, rel=1e-9)


def test_wheel_kinematics_round_trip_and_slip_bounds():
    xy = CAL.wheel_xy
    steer = np.array([0.2, 0.18, 0.0, 0.0])
    ground = wheel_ground_speed(20.0, 0.0, 0.4, steer, xy)
    np.testing.assert_allclose(cg_speed_from_wheels(ground, 0.0, 0.4, steer, xy), 20.0, rtol=1e-12)
    s = slip_ratio(np.array([0.0, 100.0, 50.0, 60.0]), 0.3, np.array([10.0, 0.0, 15.0, 18.0]))
    assert s[0] == -1.0 and s[1] == 1.0 and s[2] == 0.0 and abs(s[3]) < 1e-12


def test_rule_surface_matches_simpful():
    from controllers.common.fuzzy import RuleSurface, infer, simpful_system
    from controllers.estimators.speed.fuzzy import FuzzySpeedOptions, designs

    rng = np.random.default_rng(3)
    for design in designs(FuzzySpeedOptions()):
        surface, fs = RuleSurface(design), simpful_system(design)
        span = max(v for _, v in design.values) - min(v for _, v in design.values)
        for x in surface.x[::3]:
            for y in surface.y[::3]:
                assert float(surface(x, y)) == pytest.approx(infer(fs, design, x, y), abs=1e-12)
        xs = rng.uniform(0, surface.x[-1] * 1.2, 150)
        ys = rng.uniform(0, surface.y[-1] * 1.2, 150)
        diff = [abs(float(surface(x, y)) - infer(fs, design, x, y)) for x, y in zip(xs, ys)]
        assert max(diff) < 1e-9 * span, (design.output, max(diff))
