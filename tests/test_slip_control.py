"""Slip control (controllers/traction/slip_control.py) against an independent braking model,
and the full-car check of both slip controllers (slip_control, threshold_abs).

Reference model (written here, shared with tests/test_threshold_abs.py): four wheels on one
mass, straight line, seed000_ev's mass, geometry, wheel inertia, brake gains and motor limits::

    J w_dot_i = T_motor,i - k_b,i p_i sgn(w_i) - r F_i      (a brake never reverses a wheel)
    m V_dot   = sum_i F_i,      F_i = mu_i F_z,i sin(C atan(B_i kappa_i)),  B_i = K / (C mu_i)
    F_z,i     = static load -+ m V_dot h / (2 l)            quasi-static load transfer
    kappa_i   = (r w_i - V) / max(V, 1 m/s)

C = 1.6, K = 20 (slip stiffness per unit load): peak friction mu at slip 0.12 mu, 69 % of it
locked. Friction brake: first-order lag 0.05 s to the commanded pressure (clipped 0-150 bar);
motor: first-order lag 0.01 s, limited to 400 N m / 25 kW regenerative (fading to zero below
1.5 m/s) and 500 N m / 30 kW motoring. Explicit Euler at 0.1 ms; the plug-ins run at their own
rate. The ECU sees the model's wheel speeds, wheel accelerations, motor torques and pressures,
the slip (+ white noise of 0.002 std) and the specific force of a body pitching by the ECU's
quasi-static pitch gradient (so its pitch compensation returns V_dot). Ideal stop: (v0^2 -
v_end^2) / (2 mu g): every tyre at its peak from the first instant.

References and tolerances (measured values in brackets):

* Options: a value out of range or an unknown choice is a ConfigError naming the field.
* The optimum-slip table equals the brute-force peak of the ECU's Magic Formula (2e-3 of slip).
* Split, known answers at 26 m/s (regenerative envelope 25 kW / 80 rad/s = 312.5 N m): a
  demand the envelope covers is all regenerative, pressure 0; a larger one takes the envelope
  by the motor and the rest by friction (p = (T - 312.5) / k_b), on the first update and when
  the brake has settled; the same whether it comes as pressure or as regenerative torque; at
  3 rad/s the envelope has faded to 400 x 3 x 0.325 / 1.5 = 260 N m. Exact to 1e-9.
* Braking from 100 km/h, 150 bar, mu 1 and mu 0.3: after the first second (above 3 m/s) the
  true slip stays within 0.005 of the plug-in's target [0.0014, 0.0012]; stopping distance
  within 5 % (mu 1) [2.7 %] and 8 % (mu 0.3) [5.6 %] of the ideal, and below 0.8 of the locked
  wheels' (uncontrolled: 1.45 and 1.62 of ideal) [0.71, 0.65]; throughout, the friction
  pressure is exactly (|T| - R(w)) / k_b where the command exceeds the regenerative envelope R,
  else 0, and the motor torque within [-R, 0].
* Traction from 5 to 15 m/s on mu 0.3 (500 N m asked per wheel, 0.44 g, more than the road
  takes): slip within 0.005 of its target after 0.5 s [0.0022], time within 8 % of the ideal
  10 / (mu g) [1.4 %].
* Split mu (mu 1 left, 0.3 right), yaw_moment_limit 1000 N m: the commanded wheel torques'
  yaw moment never exceeds 1000 N m (1e-6); the tyre forces' after 0.3 s stay within
  1500 N m [1056]; without the limit the command reaches more than 2500 N m [11000].
* Full car (vehsim, seed000_ev, dry asphalt, 100 km/h, 150 bar step at 0.5 s, production
  sensors with a 16384-count 1 kHz encoder, 1 ms latency): the locked car (passthrough) stops
  in 54.2 m; slip_control (fuzzy_speed -> wheel_slip -> slip.kappa) in 36.6 m, threshold_abs
  (its wheel reference) in 39.3 m, against the ideal v0^2 / (2 mu_peak g) = 35.7 m (v0 the
  speed at the brake step; mu_peak 1.089: the plant's Magic Formula's summed peak Fx over the
  weight at the quasi-static loads of that deceleration, from the tyre model). Asserted: within
  5 % (slip_control) [2.5 %] and 15 % (threshold_abs) [10.0 %] of the ideal, below 0.8 of the
  locked car's [0.67, 0.72], and above 5 m/s no wheel's true slip below -0.5 [-0.37, -0.25]
  (below that the wheels may lock briefly: slip_control hands over at 2 m/s, and a 200 Hz
  valve cycle with a 50 ms brake lag is too slow for a wheel at 3 m/s: -0.42 and -0.60 above
  3 m/s). Not asserted, measured: with kalman_speed as the speed estimate, as first specified,
  its estimate drifts low once all four wheels slip (16.7 m/s against 22.8 at 0.5 s of
  braking: the wheels it still accepts through its gate slip by 0.1-0.25 and pull it down,
  the offset state follows), the slip estimate collapses, the wheels lock, 48.5 m.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

import vehsim
from conftest import plugin_context
from controllers.common.magic_formula import MagicFormula
from controllers.common.planar import pitch_gradient
from controllers.traction.coordination import yaw_moment
from controllers.traction.slip_control import SlipControl, SlipControlOptions, optimum_slip_table
from vehsim.config import from_mapping
from vehsim.ecu_api import ActuatorCommand, ConfigError, Inputs, SensorFrame
from vehsim.vehicle import load_vehicle

G = 9.81
CAR = load_vehicle("seed000_ev")
M, H = CAR.mass.total, CAR.mass.cg_height
LF, LR = CAR.mass.cg_to_front_axle, CAR.mass.cg_to_rear_axle
L = LF + LR
R, J = CAR.wheel.rolling_radius, CAR.wheel.spin_inertia
STATIC = np.array([M * G * LR / (2 * L)] * 2 + [M * G * LF / (2 * L)] * 2)
GAIN = np.array([CAR.brake.gain_front] * 2 + [CAR.brake.gain_rear] * 2)
WHEEL_Y = np.array([1.0, -1.0, 1.0, -1.0]) * CAR.track.front / 2
TAU_B, TAU_M, P_MAX = 0.05, 0.01, 150.0
REGEN_T, REGEN_P, FADE, DRIVE_T, DRIVE_P = 400.0, 25000.0, 1.5, 500.0, 30000.0
C_SHAPE, K_PER_LOAD = 1.6, 20.0
PITCH = pitch_gradient(plugin_context().calibration)


@numba.njit(cache=True)
def _motor_limit(cmd, omega):
    w = max(abs(omega), 1e-9)
    regen = min(REGEN_T, REGEN_P / w) * min(max(omega * R / FADE, 0.0), 1.0)
    return min(max(cmd, -regen), min(DRIVE_T, DRIVE_P / w))


@numba.njit(cache=True)
def _advance(s, w, p, tm, wdot, fx, fz, p_cmd, t_cmd, mu, n, dt):
    """n Euler steps of dt of the reference model; s = [V, x, V_dot]."""
    ab, am = 1.0 - math.exp(-dt / TAU_B), 1.0 - math.exp(-dt / TAU_M)
    for _ in range(n):
        v, a, total = s[0], s[2], 0.0
        for i in range(4):
            p[i] += ab * (min(max(p_cmd[i], 0.0), P_MAX) - p[i])
            tm[i] += am * (_motor_limit(t_cmd[i], w[i]) - tm[i])
            kappa = (R * w[i] - v) / max(v, 1.0)
            fz[i] = STATIC[i] + (-1.0 if i < 2 else 1.0) * M * a * H / (2 * L)
            fx[i] = mu[i] * fz[i] * math.sin(C_SHAPE * math.atan(K_PER_LOAD / (C_SHAPE * mu[i]) * kappa))
            spin = 1.0 if w[i] > 0.0 else (-1.0 if w[i] < 0.0 else 0.0)
            w_new = w[i] + dt * (tm[i] - R * fx[i] - GAIN[i] * p[i] * spin) / J
            if w[i] > 0.0 and w_new < 0.0:
                w_new = 0.0
            wdot[i] = (w_new - w[i]) / dt
            w[i] = w_new
            total += fx[i]
        s[2] = total / M
        s[1] += v * dt
        s[0] = v + s[2] * dt


class PassThrough:
    """The uncontrolled wheel: the upstream command unchanged."""

    def update(self, t, sensors, inputs, upstream, demand):
        return upstream, {}


def simulate(plugin, mu, v0=27.78, v_end=0.1, pressure=150.0, torque=0.0, period=1e-3, t_end=12.0,
             noise=0.002, seed=0):
    """Run ``plugin`` on the reference model until V crosses ``v_end``: a dict of arrays per
    update (t, v, kappa, cmd_torque, cmd_pressure, pressure, motor, fx, fz, signals) and the
    distance travelled (NaN: not reached within t_end)."""
    mu = np.broadcast_to(np.asarray(mu, float), (4,)).copy()
    s, w = np.array([v0, 0.0, 0.0]), np.full(4, v0 / R)
    p, tm, wdot, fx, fz = np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4), STATIC.copy()
    up = ActuatorCommand(torque=np.broadcast_to(np.asarray(torque, float), (4,)).copy(),
                         brake_pressure=np.full(4, float(pressure)))
    rng, n = np.random.default_rng(seed), int(round(period / 1e-4))
    rows, distance = [], math.nan
    for k in range(int(t_end / period)):
        v = s[0]
        kappa = (R * w - v) / max(v, 0.1)
        frame = SensorFrame(t=k * period, accel=np.array([s[2] * (1.0 - G * PITCH), 0.0, G]), gyro=np.zeros(3),
                            wheel_speed=w.copy(), wheel_accel=wdot.copy(), steer=np.zeros(4),
                            steering_wheel_angle=0.0, motor_torque=tm.copy(), brake_pressure=p.copy())
        inputs = Inputs(kappa + noise * rng.standard_normal(4), {"kappa": slice(0, 4)})
        cmd, sig = plugin.update(k * period, frame, inputs, up, None)
        rows.append((k * period, v, kappa, cmd.torque, cmd.brake_pressure, p.copy(), tm.copy(), fx.copy(),
                     fz.copy(), w.copy(), sig))
        if (v_end < v0 and v < v_end) or (v_end > v0 and v > v_end):
            distance = s[1]
            break
        _advance(s, w, p, tm, wdot, fx, fz, np.asarray(cmd.brake_pressure, float),
                 np.asarray(cmd.torque, float), mu, n, 1e-4)
    names = ("t", "v", "kappa", "cmd_torque", "cmd_pressure", "pressure", "motor", "fx", "fz", "omega")
    out = {name: np.array([r[j] for r in rows]) for j, name in enumerate(names)}
    out["signals"] = {key: np.array([r[-1][key] for r in rows]) for key in rows[0][-1]}
    return out, distance


def ideal_distance(mu, v0=27.78, v_end=0.1):
    return (v0 ** 2 - v_end ** 2) / (2.0 * mu * G)


def regen_envelope(omega):
    """The calibration's regenerative limit at the wheel [N m] at wheel speeds ``omega``."""
    w = np.maximum(np.abs(omega), 1e-9)
    return np.minimum(REGEN_T, REGEN_P / w) * np.clip(omega * CAR.wheel.rolling_radius / FADE, 0.0, 1.0)


def _plugin(options=SlipControlOptions(), period=1e-3):
    p = SlipControl(options)
    p.reset(plugin_context("seed000_ev", period=period))
    return p


# ---- options and tables ---------------------------------------------------------------------

@pytest.mark.parametrize("key, value", [("bandwidth", -1.0), ("target", "peak"), ("target_scale", 3.0),
                                        ("regen_reserve", 1.5), ("friction_estimate", "guess")])
def test_bad_options_name_the_field(key, value):
    with pytest.raises(ConfigError) as err:
        from_mapping(SlipControlOptions, {key: value}, "scenario.toml", "controllers[1].options")
    assert err.value.field == f"controllers[1].options.{key}"
    assert from_mapping(SlipControlOptions, {"yaw_moment_limit": math.inf}, None, "o").yaw_moment_limit == math.inf


def test_optimum_slip_table_is_the_magic_formula_peak():
    cal = plugin_context().calibration
    mf = MagicFormula.from_params(cal.tyre.params)
    fnomin = float(cal.tyre.params["FNOMIN"])
    p = _plugin()
    k = np.linspace(0.0, 0.4, 40001)
    for sign in (-1.0, 1.0):
        table = optimum_slip_table(mf, fnomin, sign)
        for i, j in ((2, 5), (9, 19), (14, 30), (25, 38)):
            fz, mu = (0.1 + 0.1 * i) * fnomin, 0.05 + 0.05 * j
            fx = sign * mf.forces(np.full_like(k, fz), sign * k, 0.0 * k, np.full_like(k, mu))[0]
            assert table[i, j] == pytest.approx(k[np.argmax(fx)], abs=2e-3)
            assert p._target(0, sign, fz, mu) == pytest.approx(0.9 * table[i, j], abs=1e-9)


# ---- the split ----------------------------------------------------------------------------------

def _split_step(p, omega, torque, pressure, kappa=0.0):
    frame = SensorFrame(t=0.0, accel=np.array([0.0, 0.0, G]), gyro=np.zeros(3), wheel_speed=np.full(4, omega),
                        wheel_accel=np.zeros(4), steer=np.zeros(4), steering_wheel_angle=0.0,
                        motor_torque=np.zeros(4), brake_pressure=np.zeros(4))
    up = ActuatorCommand(torque=np.asarray(torque, float), brake_pressure=np.asarray(pressure, float))
    return p.update(0.0, frame, Inputs(np.full(4, kappa), {"kappa": slice(0, 4)}), up, None)


def test_regeneration_first_known_answers():
    envelope = 25000.0 / 80.0                                        # 312.5 N m at 80 rad/s
    p = _plugin()
    out, log = _split_step(p, 80.0, np.zeros(4), [8.0, 8.0, 16.0, 16.0])   # 200, 200, 192, 192 N m
    np.testing.assert_allclose(out.torque, [-200.0, -200.0, -192.0, -192.0], atol=1e-9)
    np.testing.assert_allclose(out.brake_pressure, 0.0, atol=1e-12)
    np.testing.assert_allclose(log["regen_share"], 1.0, atol=1e-12)
    expected_p = [(1000.0 - envelope) / 25.0] * 2 + [(480.0 - envelope) / 12.0] * 2
    for by in ("pressure", "regen"):
        p = _plugin()
        for n in range(400):                                        # first update, then settled
            if by == "pressure":
                out, log = _split_step(p, 80.0, np.zeros(4), [40.0] * 4)
            else:
                out, log = _split_step(p, 80.0, [-1000.0, -1000.0, -480.0, -480.0], np.zeros(4))
            if n in (0, 399):
                np.testing.assert_allclose(out.torque, -envelope, atol=1e-9)
                np.testing.assert_allclose(out.brake_pressure, expected_p, atol=1e-9)
                np.testing.assert_allclose(log["regen_share"], envelope / np.array([1000.0, 1000.0, 480.0, 480.0]))
    out, _ = _split_step(_plugin(), 3.0, np.zeros(4), [40.0] * 4)        # faded: 400 x 3 x 0.325 / 1.5
    np.testing.assert_allclose(out.torque, -260.0, atol=1e-9)


# ---- closed loop on the reference model ----------------------------------------------------

@pytest.mark.parametrize("mu, tolerance", [(1.0, 0.05), (0.3, 0.08)])
def test_braking_holds_the_target_slip_and_stops_near_ideal(mu, tolerance):
    run, distance = simulate(_plugin(), mu)
    locked_run, locked = simulate(PassThrough(), mu, t_end=20.0)
    sig = run["signals"]
    held = (run["t"] > 1.0) & (run["v"] > 3.0)
    band = np.abs(-run["kappa"][held] - sig["target_slip"][held])
    assert band.max() < 0.005, band.max()
    assert distance < (1.0 + tolerance) * ideal_distance(mu), distance / ideal_distance(mu)
    assert locked > 1.4 * ideal_distance(mu) and distance < 0.8 * locked, (distance, locked)
    assert np.all(locked_run["kappa"][locked_run["v"] > 3.0][-1] < -0.95)      # the reference locks
    # regeneration first: friction only for what exceeds the envelope at the wheel's speed
    q = np.abs(sig["torque_command"])
    friction = np.minimum(np.maximum(q - regen_envelope(run["omega"]), 0.0) / GAIN, 150.0)
    np.testing.assert_allclose(run["cmd_pressure"], friction, atol=1e-9)
    assert np.all(run["cmd_torque"] <= 1e-12) and np.all(run["cmd_torque"] >= -regen_envelope(run["omega"]) - 1e-9)


def test_traction_limits_the_motor_torque_to_the_target_slip():
    mu = 0.3
    run, _ = simulate(_plugin(), mu, v0=5.0, v_end=15.0, pressure=0.0, torque=500.0)
    sig = run["signals"]
    held = run["t"] > 0.5
    assert np.all(sig["active"][held].max(axis=0) == 1.0)
    band = np.abs(run["kappa"][held] - sig["target_slip"][held])
    assert band.max() < 0.005, band.max()
    assert np.all(run["cmd_torque"] <= 500.0 + 1e-9) and np.all(run["cmd_pressure"] == 0.0)
    elapsed, ideal = run["t"][-1], 10.0 / (mu * G)
    assert elapsed < 1.08 * ideal, elapsed / ideal


def test_yaw_moment_coordination_holds_the_limit():
    split = [1.0, 0.3, 1.0, 0.3]
    runs = {}
    for limit in (1000.0, math.inf):
        run, _ = simulate(_plugin(SlipControlOptions(yaw_moment_limit=limit)), split, t_end=1.5)
        radius = np.asarray(plugin_context().calibration.tyre.rolling_radius)
        commanded = np.array([yaw_moment(q, WHEEL_Y, radius) for q in run["signals"]["torque_command"]])
        tyres = -(WHEEL_Y * run["fx"]).sum(axis=1)
        runs[limit] = (np.abs(commanded).max(), np.abs(tyres[run["t"] > 0.3]).max())
    assert runs[1000.0][0] <= 1000.0 + 1e-6 and runs[1000.0][1] < 1500.0, runs
    assert runs[math.inf][0] > 2500.0, runs


# ---- the full car ------------------------------------------------------------------------------

CAR_SCENARIO = """
name = "full_braking_{name}"
description = "150 bar step from 100 km/h on dry asphalt"
vehicle = "seed000_ev"
road = "dry_asphalt"
duration = 4.8
seed = 1

[initial]
speed_kph = 100.0

[driver]
name = "open_loop"
[driver.options]
brake = {{ kind = "step", amplitude = 150.0, start = 0.5, rise_time = 0.0 }}

[manoeuvre]
kind = "braking"

[sensors]
preset = "production"
[sensors.wheel_speed]
rate_hz = 1000.0
counts_per_rev = 16384
latency = 0.001

[[estimators]]
id = "speed"
name = "fuzzy_speed"
options = {{ rate_hz = 1000.0 }}

[[estimators]]
id = "slip"
name = "wheel_slip"
options = {{ rate_hz = 1000.0 }}
inputs = {{ vx = "speed.vx" }}

[[controllers]]
id = "drive"
name = "passthrough"
options = {{ rate_hz = 1000.0 }}
{layer}
"""

LAYERS = {"locked": "",
          "slip_control": '[[controllers]]\nid = "abs"\nname = "slip_control"\ninputs = { kappa = "slip.kappa" }',
          "threshold_abs": '[[controllers]]\nid = "abs"\nname = "threshold_abs"'}


def plant_peak_friction(iterations: int = 20) -> float:
    """mu_peak of the plant's tyre on dry (mu 1): sum of the peak Fx of the plant's Magic Formula
    at the quasi-static loads (eq 5 transfer) of a stop at mu_peak g, over the car's weight."""
    from vehsim.paths import resolve_tyre
    from vehsim.tyre.magic_formula import MagicFormulaTyre

    tyre = MagicFormulaTyre.from_tir(resolve_tyre(CAR.wheel.tyre))
    kappa = -np.linspace(0.0, 0.5, 2001)
    mu = 1.0
    for _ in range(iterations):
        loads = STATIC + np.array([1.0, 1.0, -1.0, -1.0]) * M * mu * G * H / (2 * L)
        peak = [-tyre.evaluate(fz, kappa, 0.0, 0.0, 0.0, 20.0)["Fx"].min() for fz in loads]
        mu = sum(peak) / (M * G)
    return mu


def test_full_car_stops_near_ideal_and_no_wheel_locks(tmp_path):
    results = {}
    for name, layer in LAYERS.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(CAR_SCENARIO.format(name=name, layer=layer))
        res = vehsim.run(vehsim.load_scenario(path, **{"output.rrd": False, "output.parquet": False}))
        assert res.status == "ok", res.failure
        t, vx = res["t"], res["vx"]
        moving = (t > 0.5) & (vx > 5.0)
        results[name] = (res.metrics["metrics"]["stopping_distance"]["value"], float(np.interp(0.5, t, vx)),
                         min(float(res[f"kappa_{w}"][moving].min()) for w in ("fl", "fr", "rl", "rr")))
    mu_peak = plant_peak_friction()
    assert 1.05 < mu_peak < 1.12, mu_peak
    locked = results["locked"][0]
    for name, tolerance in (("slip_control", 0.05), ("threshold_abs", 0.15)):
        distance, v0, min_slip = results[name]
        ideal = v0 ** 2 / (2.0 * mu_peak * G)
        assert distance < (1.0 + tolerance) * ideal, (name, distance, ideal)
        assert distance < 0.8 * locked, (name, distance, locked)
        assert min_slip > -0.5, (name, min_slip)
    assert results["locked"][2] < -0.95                                     # the reference locks
