"""Validation of the first-order transient slip model for the Magic Formula."""

import math

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim.tyre.dahl import DYN_OUT_FX, DYN_OUT_FY, DYN_OUT_MZ, N_DYN_OUT
from vehsim.tyre.magic_formula import N_OUT, OUT_SIGMAX, OUT_SIGMAY, MagicFormulaTyre
from vehsim.tyre.transient import MFT_N_STATE, TransientParams, mf_transient_step

TIRS = ("models/tyres/pacejka_205_60R15.tir", "models/tyres/ev_225_55R17.tir")


def _step_response(tyre, which, vx=20.0, dt=1e-3, n=400, size=1.0):
    p, tp = tyre.p, TransientParams().vector()
    st = np.zeros(MFT_N_STATE)
    mf, out = np.zeros(N_OUT), np.zeros(N_DYN_OUT)
    fz = tyre.fnomin
    vsx, vsy = (0.01 * size * vx, 0.0) if which == "x" else (0.0, -vx * math.tan(math.radians(size)))
    f = np.zeros(n)
    for k in range(n):
        mf_transient_step(p, tp, st, fz, 1.0, 1.0, vx, -vsy, vsx, vsy, 0.0, (vx + vsx) / 0.3,
                          tyre.nompres, 121, dt, mf, out)
        f[k] = out[DYN_OUT_FX] if which == "x" else out[DYN_OUT_FY]
    sigma = mf[OUT_SIGMAX] if which == "x" else mf[OUT_SIGMAY]
    dist = vx * dt * np.arange(1, n + 1)
    return dist, f, sigma


def test_relaxation_length_63_percent():
    """Reference: first-order relaxation (Pacejka 2012 sec. 7.2): after a step in slip at constant
    speed the force reaches 1 - 1/e = 63.2 % of its final value after a rolled distance equal to
    the relaxation length (MF 5.2 PTY/PTX and MF 6.1 Kya/Cy, Kxk/Cx).  Step: alpha 0 -> 1 deg
    (and kappa 0 -> 1 %), Vx = 20 m/s, dt = 1 ms.  Tolerance 5 % of the relaxation length."""
    for tir in TIRS:
        tyre = MagicFormulaTyre.from_tir(tir)
        for which in ("y", "x"):
            dist, f, sigma = _step_response(tyre, which)
            f = f - _step_response(tyre, which, size=0.0)[1]   # the MF's zero-slip offset
            final = f[-1]
            assert abs(final) > 10.0
            if which == "y":
                assert final < 0.0          # vsy < 0 (Vy > 0, alpha = +1 deg): Fy < 0 (ISO)
            r = f / final
            d63 = np.interp(1.0 - math.exp(-1.0), r, dist)
            print(f"{tir.split('/')[-1]} {which}: sigma = {sigma:.4f} m, d63 = {d63:.4f} m, "
                  f"error {100*(d63/sigma-1):+.2f} %")
            assert abs(d63 / sigma - 1.0) < 0.05


def test_standstill_finite_and_damped():
    """At Vx = 0 with a small oscillating wheel slip velocity the states stay finite and the
    force bounded by the friction limit (no 1/Vx singularity); zero deflection gives only the
    Magic Formula's zero-slip offset (< 5 % of Fz)."""
    tyre = MagicFormulaTyre.from_tir(TIRS[1])
    st = np.zeros(MFT_N_STATE)
    mf, out = np.zeros(N_OUT), np.zeros(N_DYN_OUT)
    fz = tyre.fnomin
    for k in range(3000):
        vs = 0.05 * math.sin(0.02 * k)
        mf_transient_step(tyre.p, TransientParams().vector(), st, fz, 1.0, 1.0, 0.0, 0.0, vs, -vs, 0.0,
                          vs / 0.3, tyre.nompres, 121, 1e-3, mf, out)
        assert math.isfinite(out[0] + out[1] + out[3]) and abs(out[0]) < 2.0 * fz
    st[:2] = 0.0
    mf_transient_step(tyre.p, TransientParams().vector(), st, fz, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                      0.0, tyre.nompres, 121, 1e-3, mf, out)
    assert abs(out[0]) < 0.05 * fz      # what remains is the MF's own zero-slip offset


def _held(tyre, fz, vx, kappa, alpha, steps=3000, dt=1e-3):
    """mf_transient_step with kappa, alpha held for ``steps`` steps: its last MF output."""
    st = np.zeros(MFT_N_STATE)
    mf, out = np.zeros(N_OUT), np.zeros(N_DYN_OUT)
    vy = vx * math.tan(alpha)
    vsx = kappa * vx
    for _ in range(steps):
        mf_transient_step(tyre.p, TransientParams().vector(), st, fz, 1.0, 1.0, vx, vy, vsx, -vy, 0.0,
                          (vx + vsx) / 0.3, tyre.nompres, 111, dt, mf, out)
    return out


def test_steady_slip_equals_steady_magic_formula():
    """Reference: the steady Magic Formula (``steady_state``, validated against MFeval). With the
    slips held until steady (3 s at Vx = 5 and 25 m/s, dt = 1 ms) the transient model's
    Fx, Fy, Mz equal the steady MF's at the same kappa, alpha over kappa in [-1, 1] (locked to
    spinning at twice the road speed) x alpha in [0, 30] deg, at FNOMIN and 1.5 FNOMIN.
    Tolerance: 0.5 % of Fz on the forces, 0.5 % of the largest |Mz| on Mz (the relaxation is an
    exact exponential, so what remains is the one-step lag of the cached stiffnesses)."""
    for tir in TIRS:
        tyre = MagicFormulaTyre.from_tir(tir)
        for fz in (tyre.fnomin, 1.5 * tyre.fnomin):
            for vx in (5.0, 25.0):
                kappa = np.linspace(-1.0, 1.0, 11)
                alpha = np.radians([0.0, 2.0, 6.0, 15.0, 30.0])
                kk, aa = (g.ravel() for g in np.meshgrid(kappa, alpha))
                ref = tyre.evaluate(fz, kk, aa, 0.0, 0.0, vx, use_mode=111)
                got = np.array([_held(tyre, fz, vx, k, a) for k, a in zip(kk, aa)])
                for name, col in (("Fx", DYN_OUT_FX), ("Fy", DYN_OUT_FY)):
                    err = np.abs(got[:, col] - ref[name]).max() / fz
                    print(f"{tir.split('/')[-1]} Fz {fz:.0f} Vx {vx}: {name} error {100 * err:.3f} % Fz")
                    assert err < 0.005, (name, fz, vx)
                mz_err = np.abs(got[:, DYN_OUT_MZ] - ref["Mz"]).max() / np.abs(ref["Mz"]).max()
                print(f"   Mz error {100 * mz_err:.3f} % of max |Mz|")
                assert mz_err < 0.005


def test_locked_wheel_stop_equals_steady_mf():
    """Reference: the steady MF car. 100 km/h straight on dry asphalt, brakes stepped at 0.2 s
    to the actuator's maximum, 150 bar (about 4 times what locks the wheels), no speed hold. A
    locked wheel's slip is steady (kappa = -1), so the transient model must stop the car where
    the steady one does: stopping distance within 2 %, and neither near the tyre's peak
    friction (mean deceleration below 0.8 g; the .tir's Fx/Fz at kappa = -1 is ~0.7)."""
    def stop(model):
        sc = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", duration=7.0, **{
            "tyre.model": model, "sensors.preset": "ideal", "output.rrd": False,
            "driver.options.brake": {"kind": "step", "amplitude": 150.0, "start": 0.2, "rise_time": 0.05}})
        res = vehsim.run(sc)
        assert res.ok, res.failure
        i0, i1 = int(np.argmax(res["t"] >= 0.2)), int(np.argmax(res["vx"] < 0.01))
        assert i1 > i0
        assert np.abs(res["omega_fl"][i0 + 300:i1]).max() < 0.5      # locked
        dist = res["x"][i1] - res["x"][i0]
        assert res["vx"][i0] ** 2 / (2 * dist) < 0.8 * 9.81
        return dist

    steady, transient = stop("mf"), stop("mf_transient")
    print(f"stopping distance: mf {steady:.2f} m, mf_transient {transient:.2f} m")
    assert transient == pytest.approx(steady, rel=0.02)
