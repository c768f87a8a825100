"""Check 4: the linear range at 80 km/h. Yaw-rate natural frequency and damping fitted to the
plant's step response within 10 % of the bicycle model (vehsim.reference.bicycle), steady yaw
gain within 5 %.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from vehsim.linear import bicycle_model
from vehsim.reference.bicycle import YawTransfer, fit_yaw_transfer, yaw_transfer
from vehsim.validate.harness import CheckResult, Row, plant_run, vehicle_and_tyre
from vehsim.validate.plots import plot_panels


def linear_step(kph: float = 80.0, target_ay: float = 1.0, stiff: bool = False):
    """The plant's yaw-rate response at ``kph`` to a steer step sized for ``target_ay``
    [m/s^2] by the bicycle model, with the bicycle model's transfer function fitted to it."""
    veh, tyre = vehicle_and_tyre("seed000_ev")
    bike = bicycle_model(veh, tyre, aligning=True)
    vx = kph / 3.6
    delta = target_ay / vx**2 * (bike.wheelbase + bike.understeer_gradient * vx**2)
    swa = math.degrees(delta * veh.steering.ratio)
    sc, res = plant_run("seed000_ev", "dry_asphalt", kph, 4.0, "open_loop",
                        {"speed_kph": kph, "rate_hz": 1000.0,
                         "steer": {"kind": "step", "amplitude": swa, "start": 0.5, "rise_time": 0.02}},
                        stiff=stiff, camber=False)
    t = res["t"]
    sel = t >= 0.4
    tt = t[sel] - t[sel][0]
    steer = 0.5 * (res["steer_fl"] + res["steer_fr"])[sel]
    r = res["yaw_rate"][sel]
    v_mean = float(res["vx"][sel].mean())
    ref = yaw_transfer(bike, v_mean)
    # T (the zero) held at the bicycle model's value: a free T makes the fit ill-posed.
    fit = fit_yaw_transfer(tt, steer, r, v_mean, ref, zero_time_constant=ref.zero_time_constant)
    fit_free = fit_yaw_transfer(tt, steer, r, v_mean, ref)
    # Consistency: the same fit on the bicycle model's own response to the same steer input
    # must return its analytic wn, zeta.
    fit_self = fit_yaw_transfer(tt, steer, ref.step_response(tt, steer), v_mean,
                                YawTransfer(v_mean, 1.3 * ref.gain, 0.7 * ref.natural_frequency,
                                            1.4 * ref.damping, ref.zero_time_constant),
                                zero_time_constant=ref.zero_time_constant)
    last = t >= t[-1] - 1.0
    gain = float(res["yaw_rate"][last].mean() / (0.5 * (res["steer_fl"] + res["steer_fr"])[last]).mean())
    return {"ref": ref, "fit": fit, "fit_free": fit_free, "fit_self": fit_self, "gain": gain, "t": tt, "steer": steer, "r": r,
            "max_ay": float(np.max(np.abs(res["ay"]))), "res": res}


def check_linear(out_dir: Path | None, quick: bool) -> CheckResult:
    t0 = time.perf_counter()
    rows, plots, measured, ok = [], [], {}, True
    runs = {}
    for stiff in (False, True):
        tag = "stiff suspension" if stiff else "nominal suspension"
        d = linear_step(stiff=stiff)
        runs[stiff] = d
        ref, fit = d["ref"], d["fit"]
        wn_e = fit.natural_frequency / ref.natural_frequency - 1
        z_e = fit.damping / ref.damping - 1
        g_e = d["gain"] / ref.gain - 1
        rr = [Row(f"{tag}: natural frequency wn [rad/s] (fit, T held at the model's)", fit.natural_frequency,
                  ref.natural_frequency, wn_e, "within 10 %", abs(wn_e) <= 0.10),
              Row(f"{tag}: damping ratio zeta [-] (fit, T held)", fit.damping, ref.damping, z_e, "within 10 %", abs(z_e) <= 0.10),
              Row(f"{tag}: steady yaw gain r/delta [1/s]", d["gain"], ref.gain, g_e, "within 5 %", abs(g_e) <= 0.05),
              Row(f"{tag}: max |ay| [m/s^2]", d["max_ay"], "< 2", None, "< 2 m/s^2", d["max_ay"] < 2.0)]
        ok &= all(r.passed for r in rr)
        ff = d["fit_free"]
        rr.append(Row(f"{tag}: wn, zeta, T with T free (ill-conditioned, not judged)", ff.natural_frequency,
                      f"zeta {ff.damping:.3f}, T {ff.zero_time_constant:.4f} s (model {ref.damping:.3f}, "
                      f"{ref.zero_time_constant:.4f} s)", ff.natural_frequency / ref.natural_frequency - 1, "reported", None))
        rows += rr
        measured.update({f"wn_error.{'stiff' if stiff else 'nominal'}": wn_e,
                         f"zeta_error.{'stiff' if stiff else 'nominal'}": z_e,
                         f"gain_error.{'stiff' if stiff else 'nominal'}": g_e})
    fs, ref = runs[False]["fit_self"], runs[False]["ref"]
    self_e = max(abs(fs.natural_frequency / ref.natural_frequency - 1), abs(fs.damping / ref.damping - 1))
    rows.append(Row("consistency: the fit on the bicycle model's own simulated response, max |wn, zeta error|",
                    self_e, 0.0, self_e, "<= 1e-4", self_e <= 1e-4))
    ok &= self_e <= 1e-4
    if out_dir is not None:
        d, dn = runs[True], runs[False]
        tt, ref = dn["t"], dn["ref"]
        panels = [("yaw rate [rad/s]", [("vehsim nominal", tt, dn["r"], "b-"), ("vehsim stiff", d["t"], d["r"], "g-"),
                                        ("bicycle model (analytic)", tt, ref.step_response(tt, dn["steer"]), "r--"),
                                        ("2nd-order fit to vehsim nominal", tt, dn["fit"].step_response(tt, dn["steer"]), "k:")]),
                  ("road-wheel angle [deg]", [("vehsim steer", tt, np.degrees(dn["steer"]), "b-")])]
        plots.append(plot_panels(out_dir / "linear_range.png", "Yaw-rate step response at 80 km/h vs the linear bicycle model", tt, panels))
    return CheckResult("4. Linear range vs bicycle model (80 km/h, |ay| < 2 m/s^2)",
                       "vehsim.reference.bicycle on vehsim.linear.bicycle_model(aligning=True); camber off",
                       "wn, zeta within 10 %, steady gain within 5 % (nominal and stiff suspension)", ok,
                       measured, rows, plots, runtime=time.perf_counter() - t0,
                       notes="wn and zeta come from a least-squares fit of G (1 + T s) / (s^2/wn^2 + 2 zeta s/wn + 1) to the "
                             "step response with the zero's time constant T held at the bicycle model's analytic value: with T "
                             "free the fit is ill-conditioned (T and wn trade off along a valley of near-equal residuals; the "
                             "free fit is reported). The same fit applied to the bicycle model's own simulated response returns "
                             "its analytic wn, zeta (consistency row).")

