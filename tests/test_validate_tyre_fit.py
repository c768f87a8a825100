"""``vehsim tyre fit`` (seed 000 section 2.2, GA-RLS) against tyres of known parameters.

Reference: the generating ``.tir`` evaluated through the plant's Magic Formula
(:class:`MagicFormulaTyre`, which matches MFeval 4.3.1 to ~1e-12, tests/test_validate_mfeval.py).
Data: a pure + combined slip grid at 0.5, 1 and 1.5 FNOMIN (kappa within +-0.3, alpha within
+-12 deg, zero camber), 1 % of the peak force of Gaussian noise (noise seed 7) where stated.
Check: the fitted curves against the true ones, noise-free, on a denser grid with two loads
the fit never saw (0.75 and 1.25 FNOMIN): RMS error per group (pure Fx, pure Fy, combined Fx,
combined Fy) within 2 % of that group's peak force.

Tests use small GAs (population and generations below the CLI defaults, stated per test) that
still meet the tolerance, to keep the suite's added time short; the defaults' figures and the
spread over five seeds are in scenarios/tyre_fit_study.py and the README.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from conftest import REPO, SCENARIOS, SHARED

from vehsim.tyre.fit import FitOptions, fit_parameters, fit_tyre
from vehsim.tyre.fit_data import ForceData, slip_grid
from vehsim.tyre.fit_groups import BOUNDS, SIGNED
from vehsim.tyre.fit_report import curve_errors
from vehsim.tyre.magic_formula import INDEX, MagicFormulaTyre
from vehsim.tyre.tir_write import write_tir

TYRES = REPO / "models" / "tyres"
START = TYRES / "ev_225_55R17.tir"
MFEVAL = SHARED / "reference" / "mfeval"
TOL = 2.0  # % of the group's peak force
FAST = FitOptions(generations=30, population=24)

#: A known tyre unlike the default start: ev_225_55R17 with these force coefficients.
TRUTH = {"PCX1": 1.55, "PDX1": 1.25, "PDX2": -0.08, "PKX1": 28.0, "PKX2": 5.0, "PEX1": 0.1,
         "PVX1": 0.03, "PHX1": 0.001, "PCY1": 1.4, "PDY1": 0.95, "PKY1": -25.0, "PKY2": 2.6,
         "PEY1": -0.4, "PVY1": 0.01, "PHY1": 0.001, "RBX1": 20.0, "RBX2": 8.0, "RCX1": 1.0,
         "REX1": -0.5, "RBY1": 18.0, "RBY2": 9.0, "RCY1": 0.95, "RVY1": -0.03, "RVY4": 60.0}


def _measure(tyre: MagicFormulaTyre, noise: float = 0.0, loads=(0.5, 1.0, 1.5), seed: int = 7) -> ForceData:
    """The slip-grid test of ``tyre`` (noise: standard deviation as a fraction of peak |F|)."""
    g = slip_grid(tyre.fnomin, tyre.longvl, loads=loads)
    r = tyre.evaluate(g["Fz"], g["kappa"], g["alpha"], g["gamma"], g["phit"], g["Vx"], use_mode=111)
    rng = np.random.default_rng(seed)
    cols = {k: g[k] for k in ("Fz", "kappa", "alpha", "gamma", "Vx")} | {"P": np.full(len(g["Fz"]), np.nan)}
    for f in ("Fx", "Fy"):
        cols[f] = r[f] + noise * np.max(np.abs(r[f])) * rng.standard_normal(len(r[f]))
    return ForceData(REPO / "synthetic.csv", cols)


def _fit(truth: MagicFormulaTyre, start: MagicFormulaTyre, opts: FitOptions, noise: float = 0.0):
    t0 = time.perf_counter()
    result = fit_parameters(start.p, _measure(truth, noise), opts)
    seconds = time.perf_counter() - t0
    errors = curve_errors(truth, result.p_fit)
    print(f"\n{truth.name} from {start.name}: " + ", ".join(f"{k} {v:.3f} %" for k, v in errors.items())
          + f" of peak; fit {seconds:.1f} s (population {opts.population}, {opts.generations} generations)")
    return result, errors


def _truth_tir(tmp_path) -> MagicFormulaTyre:
    return MagicFormulaTyre.from_tir(write_tir(START, TRUTH, tmp_path / "truth.tir"))


def test_bounds_hold_every_known_tyre():
    """eq 18's bounds contain the coefficients of every bundled file (and of MFeval's examples
    where ../shared is present): a fit can reach them."""
    files = sorted(TYRES.glob("*.tir")) + (sorted(MFEVAL.glob("*.tir")) if MFEVAL.is_dir() else [])
    for path in files:
        tyre = MagicFormulaTyre.from_tir(path)
        for key, (lo, hi) in BOUNDS.items():
            v = abs(tyre.param(key)) if key in SIGNED else tyre.param(key)
            assert lo <= v <= hi, (path.name, key, v)


def test_identifies_a_known_tyre_from_noisy_data(tmp_path):
    """1 % noise of peak force: every group's curves within 2 % RMS of the true ones (population
    24, 30 generations). The single camber freezes the camber terms, and says so."""
    truth = _truth_tir(tmp_path)
    start = MagicFormulaTyre.from_tir(START)
    result, errors = _fit(truth, start, FAST, noise=0.01)
    assert max(errors.values()) < TOL, errors
    start_errors = curve_errors(truth, start.p)
    assert min(start_errors.values()) > 3.0, start_errors          # the start is really elsewhere
    fy = next(g for g in result.groups if g.group.name == "fy")
    assert "PKY6" in fy.frozen and "one camber" in fy.frozen["PKY6"] and "PKY6" not in fy.keys
    assert len(fy.keys) + len(fy.frozen) == 22
    for g in result.groups:            # the noise floor: the fit cannot beat 1 % RMS of peak on the data
        assert 0.5 < 100 * g.rms / g.peak < 1.5, (g.group.name, g.rms, g.peak)


def test_same_seed_same_fit_other_seed_other_path(tmp_path):
    """Deterministic for a seed (bit-identical parameters); another seed takes another path."""
    truth = _truth_tir(tmp_path)
    start = MagicFormulaTyre.from_tir(START)
    data = _measure(truth, 0.01)
    opts = FitOptions(generations=5, population=10, groups=("fx",), refine_starts=1, ls_max_nfev=2)
    a, b = (fit_parameters(start.p, data, opts).p_fit for _ in range(2))
    c = fit_parameters(start.p, data, FitOptions(**{**opts.__dict__, "seed": 1})).p_fit
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.skipif(not (MFEVAL / "MagicFormula61_Parameters.tir").is_file(),
                    reason=f"MFeval reference files not found at {MFEVAL} (../shared absent)")
def test_identifies_the_mfeval_mf61_reference_tyre():
    """MFeval's MF 6.1 example tyre (FNOMIN 6752 N) from the generic start (FNOMIN 4000 N),
    noise-free data: within 2 % RMS per group (population 24, 30 generations)."""
    truth = MagicFormulaTyre.from_tir(MFEVAL / "MagicFormula61_Parameters.tir")
    _, errors = _fit(truth, MagicFormulaTyre.from_tir(START), FAST)
    assert max(errors.values()) < TOL, errors


CROSS = [pytest.param(TYRES / "pacejka_205_60R15.tir", id="bundled_pacejka_mf52"),
         pytest.param(MFEVAL / "MagicFormula52_Parameters.tir", id="mfeval_mf52",
                      marks=pytest.mark.skipif(not (MFEVAL / "MagicFormula52_Parameters.tir").is_file(),
                                               reason=f"MFeval reference files not found at {MFEVAL}"))]


@pytest.mark.parametrize("path", CROSS)
def test_fits_an_mf52_tyre_in_the_mf61_form(path):
    """An MF 5.2 tyre fitted in the MF 6.1 form of the start file. The forms differ (MF 5.2's
    camber shift PHY3, its Kya law) and the start's FNOMIN differs, and with it the meaning of
    the load terms the 11-parameter Fx group leaves out (PEX3, PHX2, PVX2): the RMS is reported
    and only a loose 5 % is asserted (measured: see the README)."""
    truth = MagicFormulaTyre.from_tir(path)
    result, errors = _fit(truth, MagicFormulaTyre.from_tir(START), FAST)
    assert int(result.p_fit[INDEX["FITTYP"]]) == 61
    assert max(errors.values()) < 5.0, errors


def test_fitted_file_runs_in_the_plant_and_the_ecu(tmp_path):
    """A fitted .tir reads in the plant, drives a short run as the scenario's tyre and
    calibrates the ECU (``[ecu] tyre``); that run's timeseries.parquet (four wheels stacked,
    the right ones mirrored to the file's side, roll camber) fits back: pure lateral group from
    another start (the MF 5.2 book tyre), in-sample RMS below 1 % of peak (population 12, 8
    generations, 400 of the run's samples)."""
    import json

    import vehsim
    from vehsim.tyre.fit_data import write_columns_csv

    truth = _truth_tir(tmp_path)
    data = _measure(truth)
    csv_path = write_columns_csv({k: v for k, v in data.columns.items() if k != "P"}, tmp_path / "d.csv")
    out = tmp_path / "fit.tir"
    fit_tyre(csv_path, out, options=FitOptions(generations=4, population=8), plots=False)
    tyre = MagicFormulaTyre.from_tir(out)
    assert tyre.fittyp == 61 and tyre.param("PKX1") != MagicFormulaTyre.from_tir(START).param("PKX1")
    sc = vehsim.load_scenario(SCENARIOS / "step_steer.toml", duration=1.0,
                              **{"tyre.file": str(out), "ecu.tyre": str(out), "output.rrd": False})
    assert sc.tyre.source == out and sc.calibration.tyre.source == str(out)
    res = vehsim.run(sc, out=tmp_path / "run")
    assert res.status == "ok" and np.all(np.isfinite(res["fy_fl"]))
    fit_tyre(tmp_path / "run" / "timeseries.parquet", tmp_path / "back.tir", start="pacejka_205_60R15",
             options=FitOptions(groups=("fy",), generations=8, population=12, max_rows=400, refine_starts=1))
    fy = json.loads((tmp_path / "back_report" / "fit.json").read_text())["groups"][0]
    assert fy["name"] == "fy" and fy["rows"] == 400 and not fy["frozen"].get("PKY6")   # camber varies
    assert fy["rms_pct_of_peak"] < 1.0 < fy["rms_start_pct_of_peak"], fy
