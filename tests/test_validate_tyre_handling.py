"""Validation: switching the tyre model keeps the car (steady cornering), or says it does not.

Reference: the steady Magic Formula car (the .tir, validated against MFeval). The 80 km/h step
steer of scenarios/step_steer.toml (seed000_ev, 1.9 deg at the road wheels, speed held),
steady values = mean over the last second. Tolerances: mf_transient 1 % (once slip is steady
it is the MF); lugre and lugre_distributed 10 % on steady ay and yaw rate (their lateral
stiffness is fitted to the .tir over the handling range; the remaining differences are the
LuGre curve's shape, no camber thrust and no aligning moment: 6-7 % measured; before the fit
they were 34 % off). Dahl has no slip stiffness: its run must carry the handling warning.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim.tyre.lugre import load_lugre_set, steady_curve
from vehsim.tyre.magic_formula import MagicFormulaTyre, cornering_stiffness
from vehsim.tyre.models import lateral_lugre


def _steady(model):
    sc = vehsim.load_scenario(SCENARIOS / "step_steer.toml", **{
        "tyre.model": model, "sensors.preset": "ideal", "output.rrd": False})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = vehsim.run(sc)
    assert res.ok, res.failure
    last = res["t"] > res["t"][-1] - 1.0
    return res["ay"][last].mean(), res["yaw_rate"][last].mean(), res, caught


@pytest.fixture(scope="module")
def reference():
    ay, r, res, caught = _steady("mf")
    assert "warnings" not in res.metrics and not caught
    return ay, r


@pytest.mark.parametrize("model, tol", [("mf_transient", 0.01), ("lugre", 0.10), ("lugre_distributed", 0.10)])
def test_steady_cornering_matches_mf(reference, model, tol):
    ay, r, res, _ = _steady(model)
    print(f"{model}: steady ay {ay:.3f} m/s^2 (mf {reference[0]:.3f}), yaw rate {r:.4f} rad/s "
          f"(mf {reference[1]:.4f})")
    assert ay == pytest.approx(reference[0], rel=tol)
    assert r == pytest.approx(reference[1], rel=tol)
    assert "warnings" not in res.metrics


def test_dahl_warns_in_a_handling_run():
    *_, res, caught = _steady("dahl")
    assert "no slip stiffness" in res.metrics["warnings"][0]
    assert any("no slip stiffness" in str(w.message) for w in caught)


def test_lugre_lateral_fit_follows_the_tir():
    """The fitted LuGre lateral curves against the MF's Fy/Fz at FNOMIN, 20 m/s, over 0-3 deg
    (the handling range the fit covers; the shapes differ, module docstring of
    vehsim.tyre.models): RMS below 0.06 (measured 0.02-0.045; the longitudinal sets:
    0.004-0.03) and within 15 % from 1 to 3 deg (below 1 deg the LuGre curve is up to 28 %
    stiffer); and the load exponent reproduces |Kya| / Fz over 0.5-1.5 FNOMIN within 10 % (a
    power law through FNOMIN against the MF's sine law: 9.7 % off at 0.5 FNOMIN, 4.9 %
    at 0.6, 6.7 % at 1.4 on ev_225_55R17), for two .tir files."""
    for tir in ("ev_225_55R17", "pacejka_205_60R15"):
        tyre = MagicFormulaTyre.from_tir(SCENARIOS.parent / "models" / "tyres" / f"{tir}.tir")
        alpha = np.radians(np.linspace(0.0, 3.0, 13))
        mf = np.abs(tyre.evaluate(tyre.fnomin, 0.0, alpha, 0.0, 0.0, 20.0, use_mode=111)["Fy"]) / tyre.fnomin
        for form in ("lumped", "distributed"):
            p = lateral_lugre(load_lugre_set("dry_asphalt"), tyre, form == "distributed")
            f = np.abs(steady_curve(p, form, np.tan(alpha), 20.0, "y"))
            rms, rel = np.sqrt(np.mean((f - mf) ** 2)), np.abs(f[4:] / mf[4:] - 1.0).max()
            print(f"{tir} {form}: RMS {rms:.4f}, max relative error 1-3 deg {100 * rel:.1f} %")
            assert rms < 0.06 and rel < 0.15, (tir, form)
            k_nom = cornering_stiffness(tyre, tyre.fnomin) / tyre.fnomin
            for share in (0.5, 0.6, 0.8, 1.2, 1.4, 1.5):
                fz = share * tyre.fnomin
                assert k_nom * share ** -p.load_exponent_y == pytest.approx(
                    cornering_stiffness(tyre, fz) / fz, rel=0.10), (tir, share)
