"""Validation: the vehicle-speed estimators against the plant's true speed.

Reference: the 14-DOF plant's truth channels (vx, kappa_<w>, pitch, ax), which the
estimators never see. Cases and tolerances (the issue's targets):

* 0.8 g braking from 100 km/h on dry asphalt and a launch on snow holding 20 % mean wheel
  slip, production sensors: RMS speed error below 0.1 m/s for the fuzzy (seed 001) and the
  Kalman estimator, over the run and over its event (where the wheels do not roll freely),
  where the naive mean of the wheel speeds is off by more than 1 m/s;
* the same stop with the ECU calibrated 15 % heavier on another tyre (6.4 % smaller radius):
  every wheel-based estimate is off by more than 1 m/s RMS (the calibration reaches the
  estimators; nothing reads the truth);
* the wheel-slip estimate chained on the Kalman speed tracks the gripping wheels' true slip
  within 0.01 and the spinning ones' within 10 %;
* the ECU's quasi-static pitch model (calibration data only) against the plant's pitch in the
  stop: within 10 %.
"""

from __future__ import annotations

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS

SPEED_ESTIMATORS = ("naive", "fuzzy", "kalman")


@pytest.fixture(scope="module")
def runs():
    names = ("speed_estimation_braking", "speed_estimation_launch", "speed_estimation_mismatch")
    return {n: vehsim.run(vehsim.load_scenario(SCENARIOS / f"{n}.toml", **{"output.rrd": False})) for n in names}


def _errors(res, pid, where=None):
    e = res[f"est.{pid}.vx"] - res["vx"]
    e = e[np.isfinite(e) & (True if where is None else where)]
    return float(np.sqrt(np.mean(e * e))), float(np.max(np.abs(e)))


def _event(res):
    """Where the wheels do not roll freely (true |kappa| > 0.01 or |ax| > 1 m/s^2, moving)."""
    kappa = np.max(np.abs([res[f"kappa_{w}"] for w in ("fl", "fr", "rl", "rr")]), axis=0)
    return ((kappa > 0.01) | (np.abs(res["ax"]) > 1.0)) & (res["vx"] > 1.0)


@pytest.mark.parametrize("case", ["speed_estimation_braking", "speed_estimation_launch"])
def test_speed_estimators_meet_the_target_where_the_wheels_do_not(runs, case):
    res = runs[case]
    assert res.ok
    hard = _event(res)
    assert np.mean(hard) > 0.4                       # the case is mostly braking / slipping
    for pid in ("fuzzy", "kalman"):
        rms, peak = _errors(res, pid)
        assert rms < 0.1 and peak < 0.3, (case, pid, rms, peak)
        assert _errors(res, pid, hard)[0] < 0.1, (case, pid, "during the event")
    assert _errors(res, "naive")[1] > 1.0
    m = res.metrics["metrics"]
    assert m["est_kalman_vx_error_rms"]["value"] == pytest.approx(_errors(res, "kalman")[0], rel=1e-9)


def test_a_miscalibrated_ecu_makes_every_wheel_based_estimate_worse(runs):
    nominal, off = runs["speed_estimation_braking"], runs["speed_estimation_mismatch"]
    np.testing.assert_array_equal(off["vx"], nominal["vx"])       # the same car: only the ECU differs
    for pid in SPEED_ESTIMATORS:
        assert _errors(off, pid)[0] > _errors(nominal, pid)[0] + 1.0, pid
    # in the cruise before braking every estimate sits at the ECU's radius: 6.4 % low
    cruise = slice(1000, 2000)
    for pid in SPEED_ESTIMATORS:
        ratio = np.mean(off[f"est.{pid}.vx"][cruise] / off["vx"][cruise])
        assert ratio == pytest.approx(0.3036 / 0.3244, abs=0.005), pid


def test_chained_slip_estimate_tracks_the_true_slip(runs):
    res = runs["speed_estimation_launch"]
    sel = (res["t"] > 1.5) & (res["t"] < 7.0)
    for w in ("fl", "fr"):        # gripping: about 1 % slip
        err = res[f"est.slip.kappa_{w}"][sel] - res[f"kappa_{w}"][sel]
        assert np.sqrt(np.mean(err ** 2)) < 0.01, w
    for w in ("rl", "rr"):        # spinning: 30 to 50 % slip
        rel = res[f"est.slip.kappa_{w}"][sel] / res[f"kappa_{w}"][sel] - 1.0
        assert np.median(np.abs(rel)) < 0.1, w


def test_the_ecu_pitch_model_matches_the_plant(runs):
    from controllers.common.planar import pitch_gradient

    res = runs["speed_estimation_braking"]
    sel = (res["t"] > 3.0) & (res["t"] < 5.0)          # steady 0.8 g
    measured = float(np.mean(res["pitch"][sel] / res["ax"][sel]))
    model = pitch_gradient(res.scenario.calibration)
    assert model == pytest.approx(measured, rel=0.1)


def test_the_kalman_radius_does_not_walk_on_a_cornering_loop():
    """Found by the 1 h soak (issue 10): on the DLC loop without GNSS the radius scale fell to
    0.76 and vx ran 3.3 m/s low, because after each turn (where ax is not dv/dt: vy r) the
    wheels corrected the speed partly through the radius. With the radius learning only after
    ``radius_learning_settle`` of straight driving, two minutes of the soak course (two laps,
    eight lane changes and four half turns, rough road) keep the scale within 5 % of the true
    1 and the speed within 0.3 m/s RMS (measured 0.974 and 0.17 m/s; before: 0.892 and
    0.92 m/s). A mitigation, not a cure: the scale still walks slowly (see the soak)."""
    sc = vehsim.load_scenario(SCENARIOS / "soak_dlc_loop.toml", duration=120.0,
                              **{"output.rrd": False, "output.parquet": False})
    res = vehsim.run(sc)
    assert res.ok, res.failure
    rms, _ = _errors(res, "kalman")
    assert abs(res["est.kalman.radius_scale"][-1] - 1.0) < 0.05 and rms < 0.3, (res["est.kalman.radius_scale"][-1], rms)
