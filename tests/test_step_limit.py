"""The plant's step limit (vehsim.plant.step_limit): a step at which the wheel slip chatters
near standstill is refused; a step just inside the limit launches like 1 ms.

Reference: the 1 ms run (test_validate_step_convergence shows it converged). The issue's
case: a full-torque launch at plant.dt = 5 ms had Fx flipping sign every step for 0.86 s, a
front wheel spinning backwards and 22 % less speed at 1 s, marked ok.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim.errors import ConfigError
from vehsim.plant.step_limit import max_step

LAUNCH = {"driver.options.torque": {"kind": "constant", "amplitude": 4000.0}, "sensors.preset": "ideal",
          "output.rrd": False}


def _launch(dt, vehicle="seed000_ev"):
    sc = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", speed_kph=0.0, duration=1.2, vehicle=vehicle,
                              **LAUNCH, **{"plant.dt": dt, "driver.options.rate_hz": 1.0 / dt,
                                           "controller.options.rate_hz": 1.0 / dt})
    res = vehsim.run(sc)
    assert res.ok, res.failure
    return res


def test_long_step_refused_with_the_allowed_range():
    with pytest.raises(ConfigError) as err:
        vehsim.load_scenario(SCENARIOS / "straight_coast.toml", **LAUNCH, **{"plant.dt": 0.005})
    e = err.value
    assert e.field == "plant.dt" and e.value == 0.005 and e.source.endswith("straight_coast.toml")
    assert "(0, 0.00183] s" in e.allowed and "slip stiffness" in e.allowed


@pytest.mark.parametrize("vehicle", ["seed000_ev", "evoque_ev"])
def test_launch_at_the_limit_matches_1ms(vehicle):
    """At the largest allowed step (rounded down to 0.1 ms): no wheel turns backwards, no
    step-to-step chatter of the wheel speeds (second differences < 0.5 rad/s after the first
    20 ms), Fx of each wheel changes sign at most twice in 1 s, and the speed at 1 s within 2 %
    of the 1 ms run."""
    from vehsim.paths import resolve_tyre
    from vehsim.tyre.magic_formula import MagicFormulaTyre

    veh = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", vehicle=vehicle).vehicle
    limit = max_step(veh, MagicFormulaTyre.from_tir(resolve_tyre(veh.wheel.tyre)))
    dt = math.floor(limit * 1e4) / 1e4
    coarse, fine = _launch(dt, vehicle), _launch(1e-3, vehicle)
    n, k0 = int(round(1.0 / dt)), int(round(0.02 / dt))
    for w in ("fl", "fr", "rl", "rr"):
        omega, fx = coarse[f"omega_{w}"], coarse[f"fx_{w}"][:n]
        assert omega.min() > -0.05, w
        assert np.abs(np.diff(omega[k0:], 2)).max() < 0.5, w
        assert np.count_nonzero(np.diff(np.sign(fx[np.abs(fx) > 1.0]))) <= 2, w
    v = [np.interp(1.0, r["t"], r["vx"]) for r in (coarse, fine)]
    print(f"{vehicle}: dt {dt * 1e3:.1f} ms, v(1 s) {v[0]:.3f} m/s against {v[1]:.3f} at 1 ms")
    assert v[0] == pytest.approx(v[1], rel=0.02)
