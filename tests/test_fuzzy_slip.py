"""Seed 001's per-wheel fuzzy slip controller (controllers/traction/fuzzy_slip.py).

References and tolerances:
* The table-2 surface (exact bilinear tabulation) against simpful's inference at random points
  inside and beyond the universe: equal to 1e-9; non-decreasing in slip and in acceleration.
* No weakening (exactly 0, the torque passed bit for bit) at slips up to 0.06 whatever the
  wheel acceleration; strong weakening (w > 0.5) when the slip is past the peak-force slip of
  the ECU's own tyre (1.5 x the Magic Formula's peak at the static load, mu 1) and rising.
* Weakening only reduces |torque| and never flips its sign (20 000 random steps with the
  state carried); braking and driving are mirror images (T, kappa, accel -> -T, -kappa,
  -accel gives -torque and the same w, exactly); brake pressures and steer pass through.
* The release is the exact first-order decay w0 exp(-n T / tau) once the slip is back (1e-12).
* Closed loop (scenarios/split_mu_braking*.toml, regenerative braking at 60 km/h on split mu,
  fixed steering): with the fuzzy DYC and slip controller the |lateral deviation| and |heading
  change| at the stop are at most 0.6 of the uncontrolled car's (measured: 1.47 m against
  3.84 m, 0.059 rad against 0.141 rad: ratios 0.38 and 0.42); no wheel's true slip goes below
  -0.5 with the slip controller, while the rear-left wheel (snow) locks without any controller
  and with the DYC alone (true slip below -0.9).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS, plugin_context
from controllers.common.fuzzy import RuleSurface, infer, simpful_system
from controllers.common.magic_formula import MagicFormula
from controllers.traction.fuzzy_slip import FuzzySlip, FuzzySlipOptions, slip_design
from vehsim.ecu_api import ActuatorCommand, Inputs, SensorFrame

DESIGN = slip_design()
SURFACE = RuleSurface(DESIGN)


def _frame(wheel_accel) -> SensorFrame:
    return SensorFrame(t=0.0, accel=np.array([0.0, 0.0, 9.81]), gyro=np.zeros(3), wheel_speed=np.full(4, 50.0),
                       wheel_accel=np.asarray(wheel_accel, float), steer=np.zeros(4), steering_wheel_angle=0.0,
                       motor_torque=np.zeros(4), brake_pressure=np.zeros(4))


def _kappa(k) -> Inputs:
    return Inputs(np.asarray(k, float), {"kappa": slice(0, 4)})


def _plugin(options=FuzzySlipOptions()):
    ctx = plugin_context("seed000_ev")
    p = FuzzySlip(options)
    p.reset(ctx)
    return p, ctx


def _step(p, torque, kappa, accel, brake=(0.0, 0.0, 0.0, 0.0)):
    cmd = ActuatorCommand(torque=np.asarray(torque, float), brake_pressure=np.asarray(brake, float),
                          steer_front=0.02, steer_rear=-0.01)
    return p.update(0.0, _frame(accel), _kappa(kappa), cmd, None)


def test_slip_surface_equals_simpful_and_is_monotone():
    fs = simpful_system(DESIGN)
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-0.1, 1.2, 300), rng.uniform(-400.0, 400.0, 300)])
    diff = [abs(SURFACE.scalar(s, a) - infer(fs, DESIGN, s, a)) for s, a in pts]
    assert max(diff) < 1e-9, max(diff)
    slips, accels = np.linspace(0.0, 0.8, 81), np.linspace(-200.0, 200.0, 81)
    w = np.array([[SURFACE.scalar(s, a) for a in accels] for s in slips])
    assert np.all(np.diff(w, axis=0) >= -1e-15) and np.all(np.diff(w, axis=1) >= -1e-15)
    assert w.min() == 0.0 and w.max() == pytest.approx(1.0)


def test_no_weakening_in_the_stable_slip_range():
    p, _ = _plugin()
    for slip in (0.0, 0.02, 0.05, 0.06):
        for accel in (-300.0, 0.0, 40.0, 300.0):
            torque = np.array([300.0, -300.0, 150.0, -150.0])
            out, log = _step(p, torque, [slip, -slip, slip, -slip], [accel, -accel, accel, -accel])
            np.testing.assert_array_equal(out.torque, torque)
            np.testing.assert_array_equal(log["weakening"], 0.0)


def test_strong_weakening_past_the_peak_when_the_slip_rises():
    ctx = plugin_context("seed000_ev")
    mf = MagicFormula.from_params(ctx.calibration.tyre.params)
    k = np.linspace(0.0, 0.5, 5001)
    peak = max(float(k[np.argmax(mf.forces(np.full_like(k, fz), k, np.zeros_like(k), np.ones_like(k))[0])])
               for fz in ctx.calibration.vehicle.static_wheel_loads)
    assert 0.1 < peak < 0.2                                    # the ECU tyre: 0.13 front, 0.147 rear
    p, _ = _plugin()
    a0 = FuzzySlipOptions().accel_scale
    out, log = _step(p, [400.0, -400.0, 0.0, 0.0], [1.5 * peak, -1.5 * peak, 0.0, 0.0], [a0, -a0, 0.0, 0.0])
    assert np.all(log["weakening"][:2] > 0.5), log["weakening"]
    assert np.all(np.abs(out.torque[:2]) < 200.0)
    # the same slip while recovering (slip falling) weakens less
    p2, _ = _plugin()
    _, log2 = _step(p2, [400.0, -400.0, 0.0, 0.0], [1.5 * peak, -1.5 * peak, 0.0, 0.0], [-a0, a0, 0.0, 0.0])
    assert np.all(log2["weakening"][:2] < log["weakening"][:2])


def test_weakening_never_raises_or_flips_the_torque():
    p, _ = _plugin()
    rng = np.random.default_rng(2)
    for _ in range(20000):
        torque = rng.uniform(-500.0, 500.0, 4) * (rng.random(4) > 0.1)
        out, log = _step(p, torque, rng.uniform(-1.0, 1.0, 4), rng.uniform(-500.0, 500.0, 4))
        assert np.all(np.abs(out.torque) <= np.abs(torque))
        assert np.all(out.torque * torque >= 0.0)
        assert np.all((log["weakening"] >= 0.0) & (log["weakening"] <= 1.0))


def test_braking_and_driving_are_mirror_images_and_brakes_pass_through():
    p_drive, _ = _plugin()
    p_brake, _ = _plugin()
    rng = np.random.default_rng(9)
    for _ in range(300):
        torque, kappa, accel = rng.uniform(0, 500, 4), rng.uniform(-0.1, 0.8, 4), rng.uniform(-300, 300, 4)
        out_d, log_d = _step(p_drive, torque, kappa, accel)
        out_b, log_b = _step(p_brake, -torque, -kappa, -accel, brake=(10.0, 10.0, 4.0, 4.0))
        np.testing.assert_array_equal(out_b.torque, -out_d.torque)
        np.testing.assert_array_equal(log_b["weakening"], log_d["weakening"])
        np.testing.assert_array_equal(out_b.brake_pressure, [10.0, 10.0, 4.0, 4.0])
        assert out_b.steer_front == 0.02 and out_b.steer_rear == -0.01


def test_release_is_a_first_order_decay_and_attack_is_instant():
    p, ctx = _plugin()
    tau = FuzzySlipOptions().release_time_constant
    _, log = _step(p, [-400.0] * 4, [-0.4] * 4, [200.0 * -1] * 4)         # locking: attack
    w0 = log["weakening"].copy()
    assert np.all(w0 > 0.8)
    for n in range(1, 31):
        _, log = _step(p, [-400.0] * 4, [-0.01] * 4, [0.0] * 4)            # recovered: release
        np.testing.assert_allclose(log["weakening"], w0 * math.exp(-n * ctx.period / tau), rtol=1e-12)
    _, log = _step(p, [400.0] * 4, [0.0] * 4, [0.0] * 4)                   # new direction: afresh
    np.testing.assert_array_equal(log["weakening"], 0.0)


# ---- closed loop -------------------------------------------------------------------------

QUIET = {"output.rrd": False, "output.parquet": False}


def _braking(name):
    res = vehsim.run(vehsim.load_scenario(SCENARIOS / f"{name}.toml", **QUIET))
    assert res.status == "ok", res.failure
    m = res.metrics["metrics"]
    min_kappa = {w: float(np.min(res[f"kappa_{w}"])) for w in ("fl", "fr", "rl", "rr")}
    return m["lateral_deviation"]["value"], m["heading_change"]["value"], min_kappa


def test_split_mu_braking_deviates_less_and_no_wheel_locks_with_control():
    lat_u, psi_u, kappa_u = _braking("split_mu_braking")
    lat_c, psi_c, kappa_c = _braking("split_mu_braking_fuzzy")
    lat_n, psi_n, kappa_n = _braking("split_mu_braking_fuzzy_no_slip")
    assert abs(lat_c) <= 0.6 * abs(lat_u) and abs(psi_c) <= 0.6 * abs(psi_u), (lat_u, lat_c, psi_u, psi_c)
    assert abs(lat_n) < abs(lat_u) and abs(psi_n) < abs(psi_u)
    assert min(kappa_c.values()) > -0.5, kappa_c
    assert kappa_u["rl"] < -0.9 and kappa_n["rl"] < -0.9, (kappa_u, kappa_n)
