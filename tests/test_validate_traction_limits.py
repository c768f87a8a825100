"""The bounds issue 15's targets are measured against (vehsim.reference.traction_limits).

References and tolerances:
* The longitudinal peak: the Magic Formula's own Fx(kappa) of the plant tyre on a dense grid
  (10^-4 in slip, independent of the bounded minimiser): the peak slip agrees to 2 x 10^-4 and
  the force to 0.01 %, driving and braking, on mu 1, 0.3 and 0.1; the peak friction scales
  with mu (Fx* / (mu Fz) the same to 0.5 % on the three surfaces: the MF's D is proportional
  to mu) while the peak slip moves with it (smaller on ice: B = K / (C D)).
* The friction-limited launch against its closed form: a car with no drag and no rolling
  resistance on a tyre without load sensitivity (PDX2 = 0, QSY1 = 0) accelerates at
  a = sum Fx* / (m + 4 J / r^2), constant, so t = v / a to 0.5 %; with the real tyre and drag
  the bound is slower than that (drag and load sensitivity only cost).
* The ideal stopping distance is v^2 / (2 mu g) exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

from vehsim.paths import resolve_tyre
from vehsim.reference import traction_limits as tl
from vehsim.tyre.magic_formula import MagicFormulaTyre
from vehsim.vehicle import GRAVITY, load_vehicle

VEHICLE = load_vehicle("seed000_ev")
TYRE = MagicFormulaTyre.from_tir(resolve_tyre(VEHICLE.wheel.tyre, VEHICLE.source))
FZ = float(VEHICLE.static_wheel_loads[0])


@pytest.mark.parametrize("mu", [1.0, 0.3, 0.1])
@pytest.mark.parametrize("braking", [False, True])
def test_peak_is_the_grid_maximum(mu, braking):
    peak = tl.longitudinal_peak(TYRE, FZ, mu, braking)
    sign = -1.0 if braking else 1.0
    grid = np.arange(1e-4, 0.5, 1e-4)
    fx = sign * TYRE.evaluate(FZ, sign * grid, 0.0, 0.0, 0.0, tl.PEAK_SPEED, P=TYRE.nompres, mu_scale_x=mu)["Fx"]
    k = int(np.argmax(fx))
    assert peak.slip == pytest.approx(sign * grid[k], abs=2e-4)
    assert abs(peak.force) == pytest.approx(fx[k], rel=1e-4)
    assert np.sign(peak.force) == sign


def test_peak_friction_scales_with_mu_and_its_slip_moves():
    peaks = {mu: tl.longitudinal_peak(TYRE, FZ, mu) for mu in (1.0, 0.3, 0.1)}
    per_mu = [p.friction / mu for mu, p in peaks.items()]
    assert max(per_mu) / min(per_mu) == pytest.approx(1.0, abs=5e-3)
    assert peaks[0.1].slip < peaks[0.3].slip < peaks[1.0].slip


def test_friction_limited_launch_closed_form():
    tyre = TYRE.with_params(PDX2=0.0, QSY1=0.0)
    vehicle = load_vehicle("seed000_ev", {"aero": {"drag_area": 0.0}})
    mu, target = 0.3, 50.0 / 3.6
    force = sum(tl.longitudinal_peak(tyre, float(fz), mu).force for fz in vehicle.static_wheel_loads)
    r, j = vehicle.wheel.rolling_radius, vehicle.wheel.spin_inertia
    a = force / (vehicle.mass.total + 4.0 * j / r**2)
    bound = tl.friction_limited_launch(vehicle, tyre, mu, target)
    assert bound.time == pytest.approx(target / a, rel=5e-3)
    assert bound.distance == pytest.approx(target**2 / (2.0 * a), rel=5e-3)
    real = tl.friction_limited_launch(VEHICLE, TYRE, mu, target)
    assert real.time > bound.time


def test_ideal_stopping_distance():
    assert tl.ideal_stopping_distance(27.0, 0.9) == pytest.approx(27.0**2 / (2 * 0.9 * GRAVITY), rel=1e-12)
    mu_peak = tl.braking_peak_friction(VEHICLE, TYRE, 1.0)
    assert 0.8 < mu_peak < 1.4
