"""Validation: seed 004's tyre-force EKF against the plant's true tyre forces and sideslip on
the 14-DOF evoque_ev, with the bundled tuning (scenarios/stacks/tyre_forces.toml).

References: the plant's ``fy_front`` / ``fy_rear`` (axle sums of the tyres' Fy), ``fx_<w>``
and ``beta``, which the ECU never sees; the plant tyre's linear cornering stiffness at the
current loads (``vehsim.reference.tyre_forces``). Metrics from 5 s on; NRMSE = RMSE / range.

* ``evoque_daily_driving`` (mild: 38-79 km/h, |ay| < 2.8 m/s^2) meets the issue's targets:
  per-axle Fy NRMSE < 10 % (measured 1.0 / 0.8 %), per-wheel Fx NRMSE < 10 % (1.3-1.8 %),
  sideslip RMS error < 0.3 deg (0.09 deg). The run stays within the issue's envelope
  (30-80 km/h, |ay| < 3 m/s^2).
* Its axle stiffness estimates are within 15 % of the tyre's linear stiffness at the current
  load (measured 11 % front, 4 % rear). Not the issue's "converges to": the estimate is what
  makes the single-track model reproduce the yaw rate and a_y, 8 % below the plant's own
  axle Fy / alpha at the front even without camber (scenarios/tyre_force_study.py, README
  Evidence), so the bound is that structural gap plus the roll camber's 10 %, a guard against
  a filter that drifts rather than a convergence criterion.
* Joint estimation: the same recorded sensors replayed with the ECU's tyre 20 % soft in
  cornering (LKY 0.8) give stiffnesses within 3 % of those from the right prior (measured
  0.1 %); with the seed's published process noise they stay at least 10 % apart (18 %).
* The ECU's roll correction of the lateral accelerometer: its roll gradient is within 10 % of
  the plant's roll per lateral acceleration (a fit over the run; measured 3 %), and the
  corrected a_y is within 0.05 m/s^2 RMS of the truth (0.027).
* ``evoque_dlc_80`` (ISO 3888-1 at 80 km/h, |ay| up to 6.6 m/s^2, beyond the seed's
  envelope), scored from 1 s so that both lane changes count: sideslip RMS error < 0.6 deg
  (measured 0.40 deg), Fy NRMSE < 5 % (1.6 / 1.3 %; relative RMSE 6.2 / 5.1 %), rear Fx NRMSE
  < 15 % (2.6-2.8 %).
"""

from __future__ import annotations

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS, recorded_frames
from controllers.common.planar import PlanarParams, lateral_acceleration
from controllers.estimators.state.ekf_tyre_forces import EkfTyreForces
from vehsim.calibration import MagicFormulaTyre, calibration_of, load_vehicle, resolve_tyre
from vehsim.channels import WHEEL_SUFFIXES
from vehsim.ecu_api import NO_INPUTS, PluginContext
from vehsim.reference.tyre_forces import tyre_force_errors
from vehsim.tyre.tir_write import write_tir

TUNED = {"q_yaw_rate": 1e-4, "stiffness_walk": 0.2}       # scenarios/stacks/tyre_forces.toml
DLC = {"beta_rms_deg": 0.6, "fy_nrmse": 0.05, "fx_rear_nrmse": 0.15}


@pytest.fixture(scope="module")
def runs():
    return {n: vehsim.run(vehsim.load_scenario(SCENARIOS / f"{n}.toml", **{"output.rrd": False}))
            for n in ("evoque_daily_driving", "evoque_dlc_80")}


@pytest.fixture(scope="module")
def daily(runs):
    return tyre_force_errors(runs["evoque_daily_driving"], "ekf")


def test_runs_are_ok(runs):
    assert all(r.status == "ok" for r in runs.values())


def test_the_mild_run_is_within_the_issues_envelope(runs):
    res = runs["evoque_daily_driving"]
    t = res["t"] >= 5.0
    assert 30.0 < 3.6 * res["speed"][t].min() and 3.6 * res["speed"][t].max() < 80.0
    assert np.abs(res["ay"][t]).max() < 3.0


def test_mild_run_meets_the_targets(daily):
    assert daily["fy_front"]["nrmse"] < 0.10 and daily["fy_rear"]["nrmse"] < 0.10
    assert all(daily[f"fx_{w}"]["nrmse"] < 0.10 for w in WHEEL_SUFFIXES)
    assert daily["beta_rms_deg"] < 0.3


def test_stiffness_is_near_the_tyres_linear_stiffness(daily):
    for axle in ("front", "rear"):
        assert daily["stiffness"][axle]["mean_relative_error"] < 0.15, daily["stiffness"][axle]


def _calibration(tmp_path=None):
    vehicle = load_vehicle("evoque_ev")
    tir = resolve_tyre(vehicle.wheel.tyre, vehicle.source)
    if tmp_path is not None:            # the ECU's tyre 20 % soft in cornering
        tir = write_tir(tir, {"LKY": 0.8}, tmp_path / "soft.tir")
    return calibration_of(vehicle, MagicFormulaTyre.from_tir(tir))


def _replayed_stiffness(res, cal, **options) -> np.ndarray:
    """Mean front and rear stiffness over the second half of the replayed run."""
    est = EkfTyreForces(EkfTyreForces.Options(**options))
    est.reset(PluginContext(cal, 0.01, 1, id="replay"))
    out = np.array([[o["c_front"], o["c_rear"]] for o in
                    (est.update(f.t, f, NO_INPUTS, None) for _, f in recorded_frames(res))])
    return out[len(out) // 2:].mean(axis=0)


def test_the_stiffnesses_are_learned_from_a_wrong_prior(runs, tmp_path):
    res = runs["evoque_daily_driving"]
    right, soft = _calibration(), _calibration(tmp_path)
    tuned = _replayed_stiffness(res, right, **TUNED), _replayed_stiffness(res, soft, **TUNED)
    np.testing.assert_allclose(tuned[1], tuned[0], rtol=0.03)
    seed_q = _replayed_stiffness(res, right), _replayed_stiffness(res, soft)
    assert np.all(np.abs(seed_q[1] / seed_q[0] - 1.0) > 0.10), seed_q


def test_roll_correction_of_the_lateral_accelerometer(runs):
    res = runs["evoque_daily_driving"]
    p = PlanarParams.from_calibration(_calibration())
    t = res["t"] >= 5.0
    ay, roll = res["ay"][t], res["roll"][t]
    assert (ay @ roll) / (ay @ ay) == pytest.approx(p.roll_gradient, rel=0.10)
    corrected = lateral_acceleration(res["sensor.ay"][t], p.roll_gradient)
    assert np.sqrt(np.mean((corrected - ay) ** 2)) < 0.05


def test_the_double_lane_change(runs):
    e = tyre_force_errors(runs["evoque_dlc_80"], "ekf", start=1.0)     # both lane changes
    assert e["beta_rms_deg"] < DLC["beta_rms_deg"]
    assert max(e["fy_front"]["nrmse"], e["fy_rear"]["nrmse"]) < DLC["fy_nrmse"]
    assert max(e["fx_rl"]["nrmse"], e["fx_rr"]["nrmse"]) < DLC["fx_rear_nrmse"]
