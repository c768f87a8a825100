"""Validation: the road-friction estimators (seed 000 sections 2-3) against the road's true
friction under each wheel, on the 14-DOF plant with production sensors.

Reference: the plant's ``mu_road_<w>`` channels, which the ECU never sees; the estimators run
on the chain's speed and slip estimates (Kalman speed without GNSS, wheel slip), one tuning
(scenarios/stacks/friction_estimation.toml). Cases and tolerances:

* ``friction_estimation_mu_step`` (0.8 -> 0.3 under +-1000 N m of alternating drive and
  regenerative torque): over the last 30 % of the run the Sage-Husa AUKF is within 0.1 on
  every wheel (the issue's target; measured 0.064-0.090, over seeds 1-3 0.066-0.093); the UKF's
  rear wheels, which reach the low road's limit, within 0.15 (measured 0.12-0.14). Not met, and
  not asserted: the issue's 0.1 for the IMM-AUKF (rear 0.32-0.33, front 0.12-0.22: it follows
  its combined model, which sees only the sum of the forces in straight driving;
  tests/test_friction_filters.py shows the same on exact data) and for the UKF's front wheels
  (0.17-0.21: they use about 60 % of the low road's friction, where a slip error of the
  chain's size moves the force as much as the friction does).
* the same run's recorded sensors replayed through each estimator offline with the plant's
  true speed and slip as its inputs (an oracle the ECU never has; it separates the filter
  from the chain's slip error): every wheel of every estimator within 0.1 over the last
  30 % (measured 0.010-0.045).
* ``mu_step_high_low`` (straight at constant speed, no excitation): every estimate holds its
  initial value (within 0.01) and is recorded as held at least 95 % of the time.
* Everywhere: the estimates stay in [mu_min, mu_max] and above the friction the wheel is seen
  to use minus the margin; the UKF's and AUKF's standard deviation in (0, mu_sigma0].
"""

from __future__ import annotations

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS, recorded_frames
from controllers.estimators.friction.imm import ImmAukfFriction
from controllers.estimators.friction.ukf import AukfFriction, UkfFriction
from vehsim.calibration import MagicFormulaTyre, calibration_of, load_vehicle, resolve_tyre
from vehsim.ecu_api import Inputs, PluginContext

ESTIMATORS = ("ukf", "aukf", "imm")
WHEELS = ("fl", "fr", "rl", "rr")


@pytest.fixture(scope="module")
def runs():
    return {n: vehsim.run(vehsim.load_scenario(SCENARIOS / f"{n}.toml", **({"output.rrd": False} | extra)))
            for n, extra in (("friction_estimation_mu_step", {}),
                             ("mu_step_high_low", {"stack": "friction_estimation"}))}


def _tail(res, name):
    return res[name][int(0.7 * len(res["t"])):]


def test_runs_are_ok(runs):
    assert all(r.status == "ok" for r in runs.values())


@pytest.mark.parametrize("pid, wheels, tolerance", [("aukf", WHEELS, 0.1), ("ukf", ("rl", "rr"), 0.15)])
def test_the_low_road_is_found(runs, pid, wheels, tolerance):
    res = runs["friction_estimation_mu_step"]
    for w in wheels:
        err = np.mean(np.abs(_tail(res, f"est.{pid}.mu_{w}") - _tail(res, f"mu_road_{w}")))
        assert err < tolerance, (pid, w, err)


def _replay(res, estimator, period=0.01):
    """The run's recorded sensors through ``estimator`` with the true vx and slip as inputs;
    returns its mu (n, 4) at each update and the truth."""
    veh = load_vehicle("seed000_ev")
    estimator.reset(PluginContext(calibration_of(veh, MagicFormulaTyre.from_tir(resolve_tyre(veh.wheel.tyre, veh.source))),
                                  period, 1, id="oracle"))
    col = {q: np.column_stack([res[f"{q}_{w}"] for w in WHEELS]) for q in ("kappa", "mu_road")}
    bus = np.zeros(5)
    inputs = Inputs(bus, {"vx": 0, "kappa": slice(1, 5)})
    mu, truth = [], []
    for i, frame in recorded_frames(res, period):
        bus[0], bus[1:5] = res["vx"][i], col["kappa"][i]
        mu.append(estimator.update(frame.t, frame, inputs, None)["mu"])
        truth.append(col["mu_road"][i])
    return np.array(mu), np.array(truth)


@pytest.mark.parametrize("cls", [UkfFriction, AukfFriction, ImmAukfFriction])
def test_with_the_true_slip_every_wheel_finds_the_low_road(runs, cls):
    mu, truth = _replay(runs["friction_estimation_mu_step"], cls())
    tail = int(0.7 * len(mu))
    err = np.mean(np.abs(mu[tail:] - truth[tail:]), axis=0)
    assert np.all(err < 0.1), err


def test_no_estimate_falls_below_the_friction_its_wheel_uses(runs):
    """The floor: a road has at least the friction a wheel is seen to use (minus the margin)."""
    res = runs["friction_estimation_mu_step"]
    for pid in ESTIMATORS:
        for w in WHEELS:
            mu, used = res[f"est.{pid}.mu_{w}"], res[f"est.{pid}.used_friction_{w}"]
            moving = np.isfinite(mu) & (res["est.kalman.vx"] >= 3.0)
            assert np.all(mu[moving] >= np.minimum(used[moving] - 0.05, 1.3) - 0.02), (pid, w)


@pytest.mark.parametrize("pid", ESTIMATORS)
def test_estimates_hold_without_excitation(runs, pid):
    res = runs["mu_step_high_low"]
    for w in WHEELS:
        mu = res[f"est.{pid}.mu_{w}"]
        assert np.max(np.abs(mu[np.isfinite(mu)] - 0.6)) < 0.01, (pid, w)
        assert np.mean(res[f"est.{pid}.held_{w}"][np.isfinite(mu)]) > 0.95, (pid, w)


@pytest.mark.parametrize("pid", ESTIMATORS)
def test_estimates_stay_in_range_with_a_bounded_sigma(runs, pid):
    for res in runs.values():
        for w in WHEELS:
            mu, sig = res[f"est.{pid}.mu_{w}"], res[f"est.{pid}.mu_sigma_{w}"]
            keep = np.isfinite(mu)
            assert np.all((mu[keep] >= 0.05 - 1e-9) & (mu[keep] <= 1.3 + 1e-9))
            # the IMM's fused variance adds the spread between its filters (eq 28)
            cap = 0.15 if pid != "imm" else 1.3
            assert np.all((sig[keep] > 0.0) & (sig[keep] <= cap + 1e-9))


def test_imm_records_its_model_probabilities(runs):
    res = runs["friction_estimation_mu_step"]
    p = res["est.imm.prob_longitudinal"] + res["est.imm.prob_combined"]
    assert np.allclose(p[np.isfinite(p)], 1.0)


def test_the_estimators_are_listed_by_name():
    from vehsim import plugins
    names = set(plugins.available("estimator"))
    assert {"ukf_friction", "aukf_friction", "imm_aukf_friction"} <= names
