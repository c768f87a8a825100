"""The slip-rate estimator (seed 002 eq 2.16, controllers/estimators/slip_rate.py): known answers.

* A wheel that adheres by the ECU's own model (omega_dot = T / (J + r^2 M)): the plain
  integration gives V = r omega and slip 0 to 1e-9 for 2 s; with the re-anchoring it settles
  at the tyre's linear-range slip F / C_kappa (to 1e-3 after 2 s); rolling free at a constant
  speed: exactly 0 either way.
* Options out of range or unknown are load errors naming the field, alone and in a scenario.
* At a standstill (omega = 0, with and without torque, with the brake held) every output is
  finite; without torque V, slip and kappa are 0; a held brake never drives V negative (a
  braked wheel rolling to a stop leaves V at 0).
* Encoder quantisation at 1 kHz (16384 counts: 0.38 rad/s) does not accumulate: over 20 s the
  quantised run's V differs from the ideal run's by at most r q / 2 + J q / (r M), and from its
  own start's error by at most J q / (r M) (eq (2)'s J d omega terms telescope to the last
  sample's error); its mean slip error over the last 4 s is within 1.2 x that over the first
  (measured 0.011 -> 0.006), while an Euler step of eq 2.16 itself on the same samples drifts
  (its mean slip error over the last 4 s >= 2 x that over the first; measured 0.021 -> 0.078).
* A locked wheel on a car braking at 0.03 g on ice passes the adhesion test (3) (its blind
  spot) but is not re-anchored: the slip gate keeps its slip below -0.9 for 6 s; with the gate
  off (anchor_slip_limit 1) the error bound lets the anchor pull it to 'adhering' after 4 s.
* Driving backwards mirrors driving forwards exactly (omega, T -> -omega, -T: V, slip ->
  -V, -slip), re-anchoring included; the returned values are the declared ones, 4 each.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import vehsim
from conftest import plugin_context
from controllers.estimators.slip_rate import SlipRateEstimator, SlipRateOptions
from vehsim.config import from_mapping
from vehsim.ecu_api import NO_INPUTS, ActuatorCommand, PluginContext, SensorFrame
from vehsim.errors import ConfigError

PERIOD = 1e-3


def _context(equal_radii: bool = False) -> PluginContext:
    ctx = plugin_context("seed000_ev", period=PERIOD)
    if not equal_radii:
        return ctx
    cal = ctx.calibration
    tyre = dataclasses.replace(cal.tyre, rolling_radius=np.full(4, float(cal.tyre.rolling_radius[0])))
    return PluginContext(dataclasses.replace(cal, tyre=tyre), PERIOD, 0, None, "sre")


def _frame(t, w, torque, brake=0.0) -> SensorFrame:
    return SensorFrame(t=t, accel=np.array([0.0, 0.0, 9.81]), gyro=np.zeros(3),
                       wheel_speed=np.broadcast_to(np.asarray(w, float), (4,)).copy(), wheel_accel=np.zeros(4),
                       steer=np.zeros(4), steering_wheel_angle=0.0,
                       motor_torque=np.broadcast_to(np.asarray(torque, float), (4,)).copy(),
                       brake_pressure=np.full(4, brake))


def _estimator(ctx, **options) -> SlipRateEstimator:
    """The estimator with the seed's eq 2.16 as written (torque share, no rolling resistance)
    and the re-anchoring unless the options say otherwise: the known answers below are of
    eq 2.16 itself and of the anchoring."""
    est = SlipRateEstimator(SlipRateOptions(**({"mass_share": "torque", "re_anchor": True} | options)))
    est.reset(ctx)
    return est


def _drive(est, omega, torque, brake=0.0) -> list[dict]:
    """Update ``est`` with rows of wheel speeds and torques (one row per period)."""
    return [est.update(k * PERIOD, _frame(k * PERIOD, w, q, brake), NO_INPUTS, ActuatorCommand())
            for k, (w, q) in enumerate(zip(omega, torque))]


# ---- known answers -------------------------------------------------------------------------

@pytest.mark.parametrize("re_anchor", [False, True])
def test_an_adhering_wheel_has_no_slip_and_the_anchor_settles_at_the_linear_slip(re_anchor):
    ctx = _context()
    cal = ctx.calibration
    J, r, m = cal.vehicle.wheel.spin_inertia, cal.tyre.rolling_radius, cal.vehicle.mass.total
    torque, n = 150.0, 2000
    accel = torque / (J + r ** 2 * m / 4)                      # eq 2.17 with lambda = 0, per wheel
    omega = 10.0 / r + np.arange(n)[:, None] * PERIOD * accel
    # the plain eq 2.16 (torque share: equal torques, m / 4 each) is exact on this rigid model
    out = _drive(_estimator(ctx, re_anchor=re_anchor, mass_share="torque"), omega, np.full((n, 4), torque))
    slip = np.array([o["slip"] for o in out])
    if not re_anchor:
        np.testing.assert_allclose(slip, 0.0, atol=1e-9)
        np.testing.assert_allclose(out[-1]["ground_speed"], r * omega[-1], rtol=1e-12)
    else:
        force = (torque - J * accel) / r                          # eq 2.18
        linear = force / cal.tyre.slip_stiffness
        np.testing.assert_allclose(slip[-1], linear / (1 + linear), atol=1e-3)
        np.testing.assert_array_equal(out[-1]["adhesion"], 1.0)
    rolling = _drive(_estimator(ctx, re_anchor=re_anchor, mass_share="torque"), np.full((500, 4), 40.0),
                     np.zeros((500, 4)))
    np.testing.assert_array_equal([o["slip"] for o in rolling], 0.0)


@pytest.mark.parametrize("key, value", [("hold_time", -1.0), ("accel_tolerance", 50.0), ("relative_tolerance", 2.0),
                                        ("anchor_time_constant", 0.0), ("detect_time_constant", math.nan),
                                        ("rate_hz", 0.0), ("re_anchor", "yes")])
def test_bad_options_are_errors_naming_the_field(key, value):
    with pytest.raises(ConfigError) as err:
        from_mapping(SlipRateOptions, {key: value}, "stack.toml", "estimators[0].options")
    assert err.value.field == f"estimators[0].options.{key}" and "stack.toml" in str(err.value)
    with pytest.raises(ConfigError, match="unknown key"):
        from_mapping(SlipRateOptions, {"anchor_tau": 0.1})
    with pytest.raises(ConfigError) as err:
        vehsim.scenario_from_dict({"name": "x", "vehicle": "seed000_ev", "duration": 0.1,
                                   "estimators": [{"name": "slip_rate_estimate", "options": {key: value}}]})
    assert err.value.field == f"estimators[0].options.{key}"


def test_outputs_are_finite_at_a_standstill_and_a_held_brake_keeps_v_at_zero():
    ctx = _context()
    est = _estimator(ctx)
    for name, w, torque, brake in (("stopped", 0.0, 0.0, 0.0), ("torque below one count", 0.0, 400.0, 0.0),
                                   ("brake held", 0.0, 0.0, 30.0)):
        out = _drive(_estimator(ctx), np.full((1000, 4), w), np.full((1000, 4), torque), brake)
        values = np.array([np.concatenate([o[k] for k in ("slip", "kappa", "ground_speed", "adhesion")])
                           for o in out])
        assert np.all(np.isfinite(values)), name
        if torque == 0.0:
            np.testing.assert_array_equal(values[:, :12], 0.0)       # slip, kappa, V
    # a braked wheel rolling to a stop: V reaches 0 and stays there
    omega = np.maximum(20.0 - np.arange(3000) * PERIOD * 10.0, 0.0)[:, None] * np.ones(4)
    out = _drive(est, omega, np.zeros((3000, 4)), brake=40.0)
    v = np.array([o["ground_speed"] for o in out])
    assert np.all(v >= 0.0) and np.all(v[-500:] == 0.0)
    np.testing.assert_array_equal(out[-1]["slip"], 0.0)


# ---- encoder quantisation: the telescoping ------------------------------------------------

def _profile(n=20000):
    """A car at 2 m/s + 0.1 m/s^2 whose wheels cycle between 0 and 0.3 slip every 4 s, and the
    torques that produce it by the ECU's own model (M = m / 4, J omega_dot = T - r M V_dot)."""
    ctx = _context(equal_radii=True)
    cal = ctx.calibration
    J, r, M = cal.vehicle.wheel.spin_inertia, float(cal.tyre.rolling_radius[0]), cal.vehicle.mass.total / 4
    t = np.arange(n) * PERIOD
    v, a = 2.0 + 0.1 * t, 0.1
    lam = 0.15 * (1.0 - np.cos(2 * np.pi * t / 4.0))
    lam_dot = 0.15 * 2 * np.pi / 4.0 * np.sin(2 * np.pi * t / 4.0)
    omega = v / (r * (1.0 - lam))
    torque = J * (a * (1.0 - lam) + v * lam_dot) / (r * (1.0 - lam) ** 2) + r * M * a
    return ctx, J, r, M, omega, torque, lam


def _euler_eq_2_16(omega, torque, J, r, M):
    """Eq 2.16 stepped by explicit Euler with the differenced wheel speed (what (2) avoids)."""
    lam = np.zeros(omega.size)
    for k in range(1, omega.size):
        w, w_dot = omega[k - 1], (omega[k] - omega[k - 1]) / PERIOD
        q = 0.5 * (torque[k - 1] + torque[k])
        lam[k] = lam[k - 1] + PERIOD * (-(w_dot / w) * lam[k - 1] + (1 + J / (r * r * M)) * w_dot / w
                                        - q / (r * r * M * w))
    return lam


def test_encoder_quantisation_does_not_accumulate():
    ctx, J, r, M, omega, torque, lam = _profile()
    q = 2 * math.pi / (16384 * PERIOD)                          # one count per period [rad/s]
    quantised = np.round(omega / q) * q
    rows = lambda x: np.repeat(x[:, None], 4, axis=1)
    ideal = _drive(_estimator(ctx, re_anchor=False), rows(omega), rows(torque))
    coarse = _drive(_estimator(ctx, re_anchor=False), rows(quantised), rows(torque))
    v_ideal = np.array([o["ground_speed"][0] for o in ideal])
    v_coarse = np.array([o["ground_speed"][0] for o in coarse])
    np.testing.assert_allclose(v_ideal, 2.0 + 0.1 * np.arange(omega.size) * PERIOD, atol=1e-6)
    dv = v_coarse - v_ideal
    assert np.abs(dv).max() <= r * q / 2 + J * q / (r * M) + 1e-9, np.abs(dv).max()
    assert np.abs(dv - dv[0]).max() <= J * q / (r * M) + 1e-9      # the start's error, and J e_n / (r M)
    slip_coarse = np.array([o["slip"][0] for o in coarse])
    first, last = np.abs(slip_coarse - lam)[:4000].mean(), np.abs(slip_coarse - lam)[-4000:].mean()
    assert last <= 1.2 * first, (first, last)
    euler = np.abs(_euler_eq_2_16(quantised, torque, J, r, M) - _euler_eq_2_16(omega, torque, J, r, M))
    assert euler[-4000:].mean() >= 2.0 * euler[:4000].mean(), (euler[:4000].mean(), euler[-4000:].mean())


def test_driving_backwards_mirrors_driving_forwards_and_returns_the_declared_values():
    ctx = _context()
    t = np.arange(3000) * PERIOD
    omega = (15.0 + 40.0 * np.clip(t - 0.2, 0.0, 0.3) - 35.0 * np.clip(t - 0.6, 0.0, 0.35))[:, None] * np.ones(4)
    torque = np.where(t < 1.5, 300.0, -120.0)[:, None] * np.array([1.0, 1.0, 0.5, 0.5])
    forward = _drive(_estimator(ctx), omega, torque)
    backward = _drive(_estimator(ctx), -omega, -torque)
    names = {s.name for s in SlipRateEstimator.OUTPUTS + SlipRateEstimator.SIGNALS}
    for f, b in zip(forward, backward):
        assert set(f) == names and all(np.shape(v) == (4,) for v in f.values())
        for k in ("slip", "kappa", "ground_speed"):
            np.testing.assert_array_equal(np.asarray(b[k]), -np.asarray(f[k]))
        np.testing.assert_array_equal(b["adhesion"], f["adhesion"])
    assert max(max(o["adhesion"]) for o in forward) == 1.0        # the anchoring took part


@pytest.mark.parametrize("limit", [0.5, 1.0])
def test_a_locked_wheel_that_passes_the_adhesion_test_is_not_re_anchored(limit):
    """On ice a locked wheel (omega constant) on a car braking at 0.03 g passes (3): r omega_dot
    - a = 0.3 m/s^2 < a_tol + rel_tol |a|. The slip gate (anchor_slip_limit 0.5) keeps it
    locked in the estimate; without it (1.0) the bound U, grown past |V* - V| after 4 s, lets (4)
    pull it to 'adhering'."""
    ctx = _context()
    r, m = ctx.calibration.tyre.rolling_radius, ctx.calibration.vehicle.mass.total
    locking, locked = 100, 6000
    omega = np.vstack([np.linspace(1.0, 0.03, locking)[:, None] * 3.0 / r, np.full((locked, 4), 0.3)])
    torque_locked = -0.3 * m / 4 * r                           # each wheel's share of m x 0.3 m/s^2, eq 2.18
    torque = np.vstack([np.full((locking, 4), -150.0), np.ones((locked, 1)) * torque_locked])
    out = _drive(_estimator(ctx, anchor_slip_limit=limit), omega, torque)
    slip = np.array([o["slip"] for o in out])[locking + 500:]
    adhesion = np.array([o["adhesion"] for o in out])[locking + 500:]
    assert np.all(adhesion[-1] == 1.0)                         # (3) is fooled ...
    if limit == 0.5:
        assert np.all(slip < -0.9), slip.max()                 # ... the gate is not
    else:
        assert np.max(slip[-1]) > -0.5, slip[-1]


def test_the_force_share_steps_every_wheel_with_the_car():
    """(2'): a rigid car with unequal torques (front 300, rear 100 N m) adhering: every wheel's
    V follows the car's speed, sum_i (T_i dt - J d omega_i) / r_i less the rolling resistance
    QSY1 sum Fz dt, over m (known answer to 1e-9), where the torque share (2) lets the front V
    run fast and the rear slow."""
    ctx = _context()
    cal = ctx.calibration
    J, r, m = cal.vehicle.wheel.spin_inertia, np.asarray(cal.tyre.rolling_radius, float), cal.vehicle.mass.total
    torque = np.array([300.0, 300.0, 100.0, 100.0])
    n = 2000
    rolling = float(cal.tyre.params["QSY1"]) * float(cal.vehicle.static_wheel_loads.sum())
    a = (torque / r).sum() / (m + J * (1.0 / r**2).sum())      # the rigid car's acceleration
    v = 10.0 + np.arange(n) * PERIOD * a
    omega = v[:, None] / r
    out = _drive(_estimator(ctx, re_anchor=False, mass_share="force"), omega, np.tile(torque, (n, 1)))
    impulse = ((torque * PERIOD - J * PERIOD * a / r) / r).sum()
    np.testing.assert_allclose(out[-1]["ground_speed"], 10.0 + (n - 1) * (impulse - rolling * PERIOD) / m, rtol=1e-9)
    plain = _drive(_estimator(ctx, re_anchor=False), omega, np.tile(torque, (n, 1)))[-1]["ground_speed"]
    assert plain[0] > v[-1] > plain[2]                        # the torque share's error
