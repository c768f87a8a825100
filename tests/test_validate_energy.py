"""Validation: energy balance with motors and brakes off.

Reference: the energy of the recorded state (kinetic incl. wheel spin, gravity, suspension
springs, anti-roll bars, tyre vertical springs) against the integrated power of aerodynamic
drag, rolling resistance (-My omega cos gamma), tyre slip (-(Fx vsx + Fy vsy) - Mz (r + omega
sin gamma) - Mx p: the tyre wrench's power on the wheel) and dampers.
Tolerance (issue 4, check 6): residual within 1 % of the dissipated energy; straight coast
and a steered coast (40 deg SWA sine). The budget without the aligning moment's work on the
cambered wheel's spin (omega sin gamma about the road normal) misses about 3 % and must fail.
"""

from __future__ import annotations

import pytest

from vehsim.validate.energy import energy_balance


@pytest.mark.parametrize("steer_deg", [0.0, 40.0])
def test_energy_closes(steer_deg):
    d = energy_balance(4.0, steer_deg)
    assert abs(d["residual"]) <= 0.01, d["residual"]


def test_incomplete_budget_fails():
    d = energy_balance(4.0, 40.0, omit=("camber_spin",))
    assert abs(d["residual"]) > 0.01, d["residual"]
