"""Validation of seed 002's Slip Ratio Estimation (eq 2.16, controllers/estimators/slip_rate.py)
against an independent one-wheel + mass model, and on the full car against the plant's truth.

Reference (written here, independent of the ECU code): J omega_dot = T - r F, M V_dot = F - F_rr,
F = sign(lambda) Fz mu_B(|lambda|), lambda the eq 2.15 slip, mu_B Burckhardt's curve
c1 (1 - exp(-c2 s)) - c3 s with his coefficients for ice, snow and dry asphalt (Burckhardt 1993,
as tabulated by Kiencke & Nielsen, Automotive Control Systems), integrated by RK4 at 20 us
(the torque linear over each 1 ms period). The estimator sees ideal frames at 1 kHz (four
identical wheels, an ECU calibration with the front tyre's radius and slip stiffness on all
four). Model errors the estimator does not know: the mass is 15 % over the calibration
(payload) and a rolling resistance of 0.012 Fz acts on the mass; the tyre is not the ECU's.

Claims (seed 002 section 2.5.2 after Fujii & Fujimoto 2007) and tolerances:
* "The SRE tracks the slip accurately": spinning up on ice (250 N m on a 65 N m grip, eq 2.15
  slip 0 -> 0.83 in 0.5 s), |estimate - truth| <= 0.005 (measured 0.0032). Holds.
* "... apart from after re-adhesion of the tyre where there is an offset ... due to the error
  not converging for omega_dot < 0": with the remedy off, after the wheel re-adheres on dry
  asphalt the slip error stays above 0.03 (measured >= 0.040, 12 x the spin-up error), matches
  -delta_V / (r omega) within 20 % (measured 14 %: the rest is second order in delta_V / (r
  omega)) and grows as omega falls under braking: the error at 5 s is >= 1.3 x that at 2 s
  (measured 1.51, while r omega fell 2.1 x and delta_V itself shrank 25 %). Holds.
* The remedy (re-anchoring in adhesion, default on): |error| <= 0.01 from 1.5 s after
  re-adhesion to the end, both for re-adhesion by a friction step ice -> dry (measured 0.93 s)
  and by a torque cut on ice (slow re-adhesion, measured 1.04 s); the same defaults.
* Braking (negative torque): a lock-up on snow to slip -0.67 and back, |error| <= 0.01 with and
  without the remedy (measured 0.0056).
* Full car, against the plant's truth: seed000_ev on ice, production sensors but wheel speed
  (16384-count encoder: 0.38 rad/s) and motor torque at 1 kHz with 1 ms latency, passthrough;
  compared in eq 2.15 form, the truth being omega re against the wheel centre's speed vx - r y
  (the car yaws as its wheels spin unequally), from 0.1 s (before, the rim speed is below one
  encoder count, 0.12 m/s, and the truth slip jumps 0 -> 0.98 within 2 ms).
  - Launch from rest, 1600 N m step, 3 s (every wheel spins at 98-99 % slip throughout): RMS <=
    0.01 and max <= 0.015 per wheel (measured RMS 0.0042-0.0051 front, 0.0007-0.0013 rear; max
    0.0078). No wheel is taken as adhering. The ISO kappa (50-150 here) is within 40 % of the
    truth at 3 s (measured -31 % to +15 %): eq 2.16's mass share m/4 is not the axle's force
    share (the fronts push 63 % of the force), so at 3 s the front V_i run 35 % above vx, the
    rear 8 % below (asserted: above and below).
  - Re-adhesion at 10 m/s: 1600 N m for 0.5 s (spin to 75 % slip), then -160 N m (regeneration
    within the grip: every wheel re-adheres by 1.9 s). Spinning, both track (RMS <= 0.01,
    measured 0.0022); from 2.5 s the plain estimate keeps an offset (RMS >= 0.025, measured
    0.035-0.041) that still grows (mean over 3.5-4 s >= 1.3 x over 2.5-2.75 s, measured 1.5-1.6),
    the re-anchored one RMS <= 0.012 (measured 0.0056-0.0072; the rest is the encoder's 0.12 m/s
    rim quantum over 10 m/s in eq 2.15's numerator).
"""

from __future__ import annotations

import dataclasses
import math
from functools import cache

import numpy as np
import pytest
from conftest import plugin_context

import vehsim
from controllers.estimators.slip_rate import SlipRateEstimator, SlipRateOptions
from vehsim.derived import wheel_slip_ratio
from vehsim.ecu_api import NO_INPUTS, ActuatorCommand, PluginContext, SensorFrame

BURCKHARDT = {"dry": (1.2801, 23.99, 0.52), "snow": (0.1946, 94.129, 0.0646), "ice": (0.05, 306.39, 0.0)}
PERIOD, SUBSTEPS = 1e-3, 20


def _context():
    cal = plugin_context("seed000_ev", period=PERIOD).calibration
    tyre = dataclasses.replace(cal.tyre, rolling_radius=np.full(4, float(cal.tyre.rolling_radius[0])),
                               slip_stiffness=np.full(4, float(cal.tyre.slip_stiffness[0])))
    return PluginContext(dataclasses.replace(cal, tyre=tyre), PERIOD, 0, None, "sre")


CTX = _context()
R = float(CTX.calibration.tyre.rolling_radius[0])
J = CTX.calibration.vehicle.wheel.spin_inertia
M = 1.15 * CTX.calibration.vehicle.mass.total / 4        # a quarter of the car, 15 % payload
FZ = M * 9.81
F_RR = 0.012 * FZ


def _slip(w: float, v: float) -> float:
    """Eq 2.15, the reference's own."""
    return (R * w - v) / max(abs(R * w), abs(v), 0.1)


def _rates(w: float, v: float, torque: float, road: str) -> tuple[float, float]:
    c1, c2, c3 = BURCKHARDT[road]
    s = _slip(w, v)
    f = math.copysign(FZ * (c1 * (1.0 - math.exp(-c2 * abs(s))) - c3 * abs(s)), s)
    return (torque - R * f) / J, (f - math.copysign(F_RR, v)) / M


def _rk4(w, v, t0, torque, road):
    """One ECU period of the reference; the torque linear between its samples."""
    h, ta, tb = PERIOD / SUBSTEPS, torque(t0), torque(t0 + PERIOD)
    for j in range(SUBSTEPS):
        q0, qm, q1 = (ta + (tb - ta) * x / SUBSTEPS for x in (j, j + 0.5, j + 1))
        k1 = _rates(w, v, q0, road)
        k2 = _rates(w + h / 2 * k1[0], v + h / 2 * k1[1], qm, road)
        k3 = _rates(w + h / 2 * k2[0], v + h / 2 * k2[1], qm, road)
        k4 = _rates(w + h * k3[0], v + h * k3[1], q1, road)
        w += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return w, v


CASES = {  # v0 [m/s], torque(t) [N m], road(t), duration [s]
    "ice_to_dry": (5.0, lambda t: 250.0 if t < 1.5 else -150.0, lambda t: "ice" if t < 0.5 else "dry", 6.0),
    "torque_cut_on_ice": (5.0, lambda t: 250.0 if t < 0.5 else (20.0 if t < 4.0 else -40.0), lambda t: "ice", 8.0),
    "braking_on_snow": (15.0, lambda t: -350.0 if t < 0.3 else -100.0, lambda t: "snow", 3.0),
}


@cache
def _run(case: str, re_anchor: bool) -> dict:
    """The reference and the estimate (front-left) at every period: t, omega, V, slip, estimates."""
    v0, torque, road, duration = CASES[case]
    # the seed's eq 2.16 as written (the torque's mass share, no rolling resistance): four equal
    # wheels, so (2') would differ only by the ECU's rolling resistance, not the reference's
    est = SlipRateEstimator(SlipRateOptions(re_anchor=re_anchor, mass_share="torque"))
    est.reset(CTX)
    w, v = v0 / R, v0
    rows = []
    for k in range(round(duration / PERIOD) + 1):
        t = k * PERIOD
        frame = SensorFrame(t=t, accel=np.array([0.0, 0.0, 9.81]), gyro=np.zeros(3), wheel_speed=np.full(4, w),
                            wheel_accel=np.zeros(4), steer=np.zeros(4), steering_wheel_angle=0.0,
                            motor_torque=np.full(4, torque(t)), brake_pressure=np.zeros(4))
        out = est.update(t, frame, NO_INPUTS, ActuatorCommand())
        rows.append((t, w, v, _slip(w, v), out["slip"][0], out["ground_speed"][0], out["adhesion"][0]))
        w, v = _rk4(w, v, t, torque, road(t))
    t, w, v, s, s_est, v_est, adh = np.array(rows).T
    return {"t": t, "w": w, "v": v, "slip": s, "error": s_est - s, "dv": v_est - v, "adhesion": adh}


def _readhesion(r: dict, after: float) -> float:
    """The first time after ``after`` the true slip is back below 0.02."""
    return float(r["t"][np.flatnonzero((r["t"] > after) & (np.abs(r["slip"]) < 0.02))[0]])


def _at(r: dict, t: float) -> int:
    return round(t / PERIOD)


@pytest.mark.parametrize("re_anchor", [False, True])
def test_spin_up_on_ice_tracks_the_true_slip(re_anchor):
    r = _run("ice_to_dry", re_anchor)
    spin = r["t"] <= 0.5
    assert r["slip"][_at(r, 0.5)] > 0.8                      # a spin, not a slip
    assert np.max(np.abs(r["error"][spin])) <= 0.005, np.max(np.abs(r["error"][spin]))


def test_the_offset_after_readhesion_is_reproduced_and_grows_as_omega_falls():
    r = _run("ice_to_dry", False)
    t, e = r["t"], r["error"]
    t_re = _readhesion(r, 0.5)
    assert 0.55 < t_re < 0.65 and np.all(r["adhesion"] == 0.0)
    after = (t > t_re + 0.05) & (t <= 5.0)
    spin_error = np.max(np.abs(e[t <= 0.5]))
    assert np.min(np.abs(e[after])) > max(0.03, 5.0 * spin_error), (np.min(np.abs(e[after])), spin_error)
    predicted = -r["dv"][after] / (R * r["w"][after])           # delta_lambda = -delta_V / (r omega)
    np.testing.assert_allclose(e[after], predicted, rtol=0.2)
    i2, i5 = _at(r, 2.0), _at(r, 5.0)
    assert r["w"][i5] < 0.5 * r["w"][i2]                       # braking: omega falls ...
    assert abs(r["dv"][i5]) < abs(r["dv"][i2])                 # ... delta_V does not grow ...
    assert abs(e[i5]) >= 1.3 * abs(e[i2]), (e[i2], e[i5])      # ... the slip error does


@pytest.mark.parametrize("case", ["ice_to_dry", "torque_cut_on_ice"])
def test_the_remedy_removes_the_offset_within_1p5_s_of_readhesion(case):
    r = _run(case, True)
    t_re = _readhesion(r, 0.5)
    late = r["t"] >= t_re + 1.5
    assert np.max(np.abs(r["error"][late])) <= 0.01, np.max(np.abs(r["error"][late]))
    assert r["adhesion"][-1] == 1.0
    plain = _run(case, False)                                   # the offset it removed
    assert np.min(np.abs(plain["error"][late])) > 0.05


@pytest.mark.parametrize("re_anchor", [False, True])
def test_braking_lock_up_on_snow_tracks(re_anchor):
    r = _run("braking_on_snow", re_anchor)
    assert np.min(r["slip"]) < -0.5 and abs(r["slip"][-1]) < 0.02
    assert np.max(np.abs(r["error"])) <= 0.01, np.max(np.abs(r["error"]))


# ---- the full car --------------------------------------------------------------------------

SCENARIO = """
name = "sre_{name}"
description = "seed000_ev on ice, torque steps, the slip-rate estimator with and without re-anchoring"
vehicle = "seed000_ev"
road = "ice"
duration = {duration}
seed = 1
[initial]
speed_kph = {speed_kph}
[driver]
name = "open_loop"
[driver.options]
torque = {torque}
[controller]
name = "passthrough"
[sensors]
preset = "production"
[sensors.wheel_speed]
rate_hz = 1000.0
counts_per_rev = 16384
latency = 0.001
[sensors.motor_torque]
rate_hz = 1000.0
latency = 0.001
[[estimators]]
id = "sre"
name = "slip_rate_estimate"
options = {{ re_anchor = true }}
[[estimators]]
id = "plain"
name = "slip_rate_estimate"
options = {{ re_anchor = false, mass_share = "torque" }}   # the seed's eq 2.16 as written
"""
WHEELS = ("fl", "fr", "rl", "rr")


def _full_car(tmp_path, name, **fields):
    path = tmp_path / f"{name}.toml"
    path.write_text(SCENARIO.format(name=name, **fields))
    res = vehsim.run(vehsim.load_scenario(path, **{"output.rrd": False, "output.parquet": False}))
    assert res.status == "ok", res.failure
    return res


def _truth_slip(res, i: int) -> np.ndarray:
    """Eq 2.15 of the plant's wheel i against its centre's speed (the car yaws on ice as the
    wheels spin unequally): vehsim.derived.wheel_slip_ratio."""
    return wheel_slip_ratio(res.channels, CTX.calibration.wheel_xy[:, 1])[:, i]


def _rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def test_full_car_launch_on_ice_tracks_the_plant_slip(tmp_path):
    res = _full_car(tmp_path, "ice_launch", duration=3.0, speed_kph=0.0,
                    torque='{ kind = "step", amplitude = 1600.0 }')
    m = res["t"] >= 0.1
    for i, w in enumerate(WHEELS):
        e = res[f"est.sre.slip_{w}"][m] - _truth_slip(res, i)[m]
        assert _rms(e) <= 0.01 and np.max(np.abs(e)) <= 0.015, (w, _rms(e), np.max(np.abs(e)))
        np.testing.assert_allclose(res[f"est.sre.slip_{w}"][m], res[f"est.plain.slip_{w}"][m], atol=0.01)
        assert np.all(res[f"est.sre.adhesion_{w}"][m] == 0.0), w
        assert abs(res[f"est.sre.kappa_{w}"][-1] / res[f"kappa_{w}"][-1] - 1.0) <= 0.4, w
    for i, w in enumerate(WHEELS):      # (2'): every wheel's V follows its centre's speed
        ground = res["vx"][-1] - res["yaw_rate"][-1] * CTX.calibration.wheel_xy[i, 1]
        assert abs(res[f"est.sre.ground_speed_{w}"][-1] / ground - 1.0) <= 0.1, w


def test_full_car_readhesion_on_ice_offset_and_remedy(tmp_path):
    torque = '[{ kind = "step", amplitude = 1600.0 }, { kind = "step", amplitude = -1760.0, start = 0.5 }]'
    res = _full_car(tmp_path, "ice_readhesion", duration=4.0, speed_kph=36.0, torque=torque)
    t = res["t"]
    spin, late, early, end = (t >= 0.1) & (t < 0.5), t >= 2.5, (t >= 2.5) & (t < 2.75), t >= 3.5
    for i, w in enumerate(WHEELS):
        truth = _truth_slip(res, i)
        assert truth[_at(res, 0.4)] > 0.5 and np.all(np.abs(truth[late]) < 0.01), w    # spun, then adheres
        e_on, e_off = res[f"est.sre.slip_{w}"] - truth, res[f"est.plain.slip_{w}"] - truth
        assert _rms(e_on[spin]) <= 0.01 and _rms(e_off[spin]) <= 0.01, w
        assert _rms(e_off[late]) >= 0.025, (w, _rms(e_off[late]))                         # the offset
        assert np.mean(np.abs(e_off[end])) > 1.3 * np.mean(np.abs(e_off[early])), w        # still growing
        assert _rms(e_on[late]) <= 0.012, (w, _rms(e_on[late]))                           # the remedy
        assert np.all(res[f"est.sre.adhesion_{w}"][spin] == 0.0) and res[f"est.sre.adhesion_{w}"][-1] == 1.0, w
