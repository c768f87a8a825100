"""Validation: quarter_car_ref over sine bumps vs seed 002's quarter-car model (eqs 3.10-3.11, table 3.3).

Reference: vehsim.reference.quarter_car (analytic zs/z0, zu/z0). quarter_car_ref has the
seed's corner values, a linear undamped tyre spring (Ku 200 kN/m), a constant rolling radius,
and roll/pitch inertias at dynamic index 1, so each corner is the seed's quarter car; the
sprung-mass displacement above the front-left wheel is compared with the road under it
(at 60 m/s, wavelength = speed / f, 5 mm amplitude).
Tolerance (issue 4, check 2): |zs/z0| within 5 % up to 15 Hz; the analytic body peak is
1.051 Hz (1.05 +/- 0.05 Hz). Shortened: five frequencies around and away from the resonances.
"""

from __future__ import annotations

import pytest

from vehsim.reference.quarter_car import QuarterCar
from vehsim.validate.quarter_car import quarter_car_point


def test_reference_figures():
    qc = QuarterCar.seed002()
    assert qc.peak(0.5, 2.0) == pytest.approx(1.05, abs=0.01)
    assert qc.tyre_frequency == pytest.approx(11.24, abs=0.02)
    assert 10.6 <= qc.peak(9.0, 13.0, unsprung=True) <= 11.8


@pytest.mark.parametrize("f", [0.7, 1.05, 3.0, 11.0, 14.0])
def test_sprung_response_magnitude(f):
    p = quarter_car_point(f, quick=True)
    qc = QuarterCar.seed002()
    assert p["zs"] == pytest.approx(abs(qc.sprung_response(p["f"])), rel=0.05)
    assert p["zu"] == pytest.approx(abs(qc.unsprung_response(p["f"])), rel=0.05)
