"""Validation: 0-60 mph of the Tesla Roadster and Nissan Leaf (seed 002 section 3.2.3, issue 4 check 3).

References: published 0-60 mph times (Roadster 3.9 s Tesla / 3.7 s Car and Driver; Leaf 10.0 s
Car and Driver / 10.2 s Edmunds, with Consumer Reports' 10.3 s and Edmunds' splits), and an
independent 1-D launch model (seed 002 eqs 3.12-3.13, rigid wheels; vehsim.reference.launch)
on the same inputs. Tolerances: 5 % about the published range; 3 % against the 1-D model.
Vehicles from published data (models/vehicles/tesla_roadster.toml, nissan_leaf.toml). The Leaf's
wheel power is identified from Car and Driver's 0-80 mph (18.7 s), a figure not checked here.
"""

from __future__ import annotations

import pytest

from vehsim.reference.launch import MPH
from vehsim.validate.acceleration import (
    LAUNCH_CASES,
    identify_wheel_power,
    launch_reference,
    ramp_to_peak,
    split_time,
)
from vehsim.validate.harness import launch_run

CASES = {c.vehicle: c for c in LAUNCH_CASES}


def band(case):
    published = [p.splits[60.0] for p in case.tests[:2]]
    return 0.95 * min(published), 1.05 * max(published)


def t60_plant(vehicle, options, power=None, duration=14.0):
    _, res = launch_run(vehicle, options, duration, wheel_power=power)
    return split_time(res["t"], res["speed"], 60 * MPH), res


def test_roadster_published_envelope():
    """Roadster 2.5 on its published envelope (3060 N m, 215 kW at the wheels, curb mass, 1 s
    ramp): 0-60 mph within [3.515, 4.095] s (5 % about 3.7 / 3.9 s; measured 3.99 s), within
    3 % of the 1-D model (measured 1.3 %), and below the tyre's peak slip (no wheel spin)."""
    case = CASES["tesla_roadster"]
    opts = ramp_to_peak(case)
    assert opts["torque"] == pytest.approx(370 * 8.27, rel=1e-3)  # published motor torque x gear
    t60, res = t60_plant(case.vehicle, opts, duration=6.0)
    lo, hi = band(case)
    assert lo <= t60 <= hi, t60
    t_ref, _ = launch_reference(case.vehicle, opts)
    assert t60 == pytest.approx(t_ref[-1], rel=0.03)
    assert res["kappa_rl"][res["vx"] > 1.0].max() < 0.1   # below the tyre's peak slip: no wheel spin


@pytest.fixture(scope="module")
def leaf_power():
    power, resid, _ = identify_wheel_power(CASES["nissan_leaf"], quick=True)
    assert abs(resid) < 0.1
    return power


def test_leaf_identified_power_predicts_published_tests(leaf_power):
    """Leaf with the wheel power identified from C&D's 0-80 mph (18.7 s; 69 kW): 0-60 mph within
    [9.5, 10.71] s (5 % about 10.0 / 10.2 s; measured 10.37 s), within 5 % of Consumer Reports'
    10.3 s and of Edmunds' 0-75 mph 16.4 s (measured 16.2 s), and within 3 % of the 1-D model."""
    case = CASES["nissan_leaf"]
    assert 55e3 < leaf_power < 80e3        # below the rated 80 kW, above seed 002's 56 kW net
    opts = ramp_to_peak(case)
    _, res = launch_run(case.vehicle, opts, 20.0, wheel_power=leaf_power)
    t60 = split_time(res["t"], res["speed"], 60 * MPH)
    lo, hi = band(case)
    assert lo <= t60 <= hi, t60
    assert t60 == pytest.approx(10.3, rel=0.05)                                      # Consumer Reports
    assert split_time(res["t"], res["speed"], 75 * MPH) == pytest.approx(16.4, rel=0.05)  # Edmunds 0-75
    t_ref, _ = launch_reference(case.vehicle, opts, leaf_power)
    assert t60 == pytest.approx(t_ref[-1], rel=0.03)


@pytest.mark.parametrize("vehicle", ["tesla_roadster", "nissan_leaf"])
def test_seed_inputs_plant_agrees_with_1d_model(vehicle):
    """Seed 002's own torque ramps (and the Leaf's fitted power line) on the published cars:
    the plant and the independent model agree, so what separates them from the published
    times is the inputs (quarter vehicle with r = 0.25 m), not the plant."""
    case = CASES[vehicle]
    opts = dict(case.seed_options, ramp_time=case.ramp_time)
    t60, _ = t60_plant(vehicle, opts)
    t_ref, _ = launch_reference(vehicle, opts)
    assert t60 == pytest.approx(t_ref[-1], rel=0.03)
