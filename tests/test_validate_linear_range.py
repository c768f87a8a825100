"""Validation: yaw-rate step response at 80 km/h in the linear range vs the bicycle model.

Reference: vehsim.reference.bicycle.yaw_transfer on vehsim.linear.bicycle_model(
seed000_ev, its tyre, aligning=True); tyres without camber (plant.tyre_camber false).
wn and zeta are fitted to the step response with the zero's time constant held at the
bicycle model's value (a free zero makes the fit ill-conditioned); the same fit on the
bicycle model's own simulated response returns its analytic values.
Tolerance (issue 4, check 4): fitted natural frequency and damping within 10 %, steady yaw
gain within 5 %, with |ay| < 2 m/s^2; nominal and stiff suspension.
"""

from __future__ import annotations

import numpy as np
import pytest

from vehsim.reference.bicycle import YawTransfer, fit_yaw_transfer
from vehsim.validate.linear_range import linear_step


@pytest.mark.parametrize("stiff", [False, True])
def test_yaw_step_matches_bicycle_model(stiff):
    d = linear_step(stiff=stiff)
    assert d["max_ay"] < 2.0
    assert d["gain"] == pytest.approx(d["ref"].gain, rel=0.05)
    assert d["fit"].natural_frequency == pytest.approx(d["ref"].natural_frequency, rel=0.10)
    assert d["fit"].damping == pytest.approx(d["ref"].damping, rel=0.10)
    # consistency: the fit recovers the model's own values from its simulated response
    assert d["fit_self"].natural_frequency == pytest.approx(d["ref"].natural_frequency, rel=1e-4)
    assert d["fit_self"].damping == pytest.approx(d["ref"].damping, rel=1e-4)


def test_fit_sees_a_different_car():
    """The fit can fail: a response with 15 % higher wn is identified as such (> 10 % off)."""
    ref = YawTransfer(22.0, 6.0, 11.8, 0.94, 0.109)
    other = YawTransfer(22.0, 6.0, 1.15 * 11.8, 0.94, 0.109)
    t = np.arange(0.0, 3.0, 0.001)
    delta = np.where(t > 0.1, 0.004, 0.0)
    fit = fit_yaw_transfer(t, delta, other.step_response(t, delta), 22.0, ref, zero_time_constant=ref.zero_time_constant)
    assert abs(fit.natural_frequency / ref.natural_frequency - 1) > 0.10
