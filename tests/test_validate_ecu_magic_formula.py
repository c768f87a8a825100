"""Validation: the ECU's vectorised Magic Formula (controllers.common.magic_formula) against
the plant's, which matches MFeval (tests/test_validate_mfeval.py).

Reference: vehsim.tyre.magic_formula.MagicFormulaTyre.evaluate (useMode 111, gamma = 0, at
the file's pressure), an independent writing of the same equations (scalar, numba). Cases:
every bundled .tir, loads 0.3-1.8 FNOMIN, kappa +-0.3, alpha +-0.2 rad, Vx 20 m/s, random
combined slip; the friction scaling mu / mu_test against the plant's mu_scale; a mirrored
wheel against the plant's TYRESIDE handling (alpha and Fy change sign). Tolerance: 1e-9 of
the peak force (both evaluate the same closed-form equations in double precision).
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers.common.magic_formula import MagicFormula
from vehsim.paths import MODELS_DIR
from vehsim.tyre import KEYS
from vehsim.tyre.magic_formula import MagicFormulaTyre

TYRES = sorted(p.name for p in (MODELS_DIR / "tyres").glob("*.tir"))
TOL = 1e-9


def _ecu(tyre: MagicFormulaTyre, mu_test: float = 1.0) -> MagicFormula:
    return MagicFormula.from_params({k: float(tyre.p[i]) for i, k in enumerate(KEYS)}, mu_test)


def _grid(tyre, n=3000, seed=0):
    rng = np.random.default_rng(seed)
    fnom = float(tyre.p[KEYS.index("FNOMIN")])
    return (rng.uniform(0.3, 1.8, n) * fnom, rng.uniform(-0.3, 0.3, n), rng.uniform(-0.2, 0.2, n))


def _plant(tyre, fz, kappa, alpha, mu_scale=1.0):
    n = len(fz)
    out = tyre.evaluate(fz, kappa, alpha, np.zeros(n), np.zeros(n), np.full(n, 20.0), use_mode=111,
                        mu_scale_x=mu_scale, mu_scale_y=mu_scale)
    return out["Fx"], out["Fy"]


@pytest.mark.parametrize("name", TYRES)
def test_combined_slip_forces_match_the_plant(name):
    tyre = MagicFormulaTyre.from_tir(MODELS_DIR / "tyres" / name)
    fz, kappa, alpha = _grid(tyre)
    fx_ref, fy_ref = _plant(tyre, fz, kappa, alpha)
    fx, fy = _ecu(tyre).forces(fz, kappa, alpha, 1.0)
    assert np.max(np.abs(fx - fx_ref)) <= TOL * np.max(np.abs(fx_ref))
    assert np.max(np.abs(fy - fy_ref)) <= TOL * np.max(np.abs(fy_ref))


@pytest.mark.parametrize("name", TYRES)
def test_lateral_force_at_zero_slip_matches_the_plant(name):
    """LoadPoint.lateral (the pure-slip Fy, used where kappa = 0) against the plant's MF at
    kappa = 0 on a road of friction 0.6, to the same 1e-9; the mirrored side equals forces'."""
    tyre = MagicFormulaTyre.from_tir(MODELS_DIR / "tyres" / name)
    fz, _, alpha = _grid(tyre)
    mu = 0.6
    _, fy_ref = _plant(tyre, fz, np.zeros(fz.size), alpha, mu_scale=mu)
    point = _ecu(tyre).at_load(fz)
    assert np.max(np.abs(point.lateral(alpha, mu) - fy_ref)) <= TOL * np.max(np.abs(fy_ref))
    np.testing.assert_array_equal(point.lateral(alpha, mu, -1.0), point.forces(0.0, alpha, mu, -1.0)[1])


def test_friction_scales_like_the_plant_and_sets_the_peak():
    """mu / mu_test scales LMUX and LMUY as the plant's road friction does; the pure-slip peak
    is mu_x Fz (4.E12)."""
    tyre = MagicFormulaTyre.from_tir(MODELS_DIR / "tyres" / "ev_225_55R17.tir")
    fz, kappa, alpha = _grid(tyre, seed=1)
    ecu = _ecu(tyre, mu_test=0.9)
    for mu in (0.2, 0.5, 0.9):
        fx_ref, fy_ref = _plant(tyre, fz, kappa, alpha, mu_scale=mu / 0.9)
        fx, fy = ecu.forces(fz, kappa, alpha, mu)
        assert np.max(np.abs(fx - fx_ref)) <= TOL * np.max(np.abs(fx_ref))
        assert np.max(np.abs(fy - fy_ref)) <= TOL * np.max(np.abs(fy_ref))
        slip = np.linspace(0.0, 0.5, 2001)
        load = np.full_like(slip, 4000.0)
        peak = np.max(ecu.forces(load, slip, 0.0, mu)[0])
        assert peak == pytest.approx(float(ecu.peak_force(4000.0, mu)), rel=1e-3)


def test_a_mirrored_wheel_is_the_mirror_image():
    tyre = MagicFormulaTyre.from_tir(MODELS_DIR / "tyres" / "ev_225_55R17.tir")
    fz, kappa, alpha = _grid(tyre, seed=2)
    ecu = _ecu(tyre)
    fx_m, fy_m = ecu.forces(fz, kappa, alpha, 1.0, side=-1.0)
    fx_ref, fy_ref = _plant(tyre, fz, kappa, -alpha)
    assert np.max(np.abs(fx_m - fx_ref)) <= TOL * np.max(np.abs(fx_ref))
    assert np.max(np.abs(fy_m + fy_ref)) <= TOL * np.max(np.abs(fy_ref))

