"""Check 1: the 14-DOF plant (stiff suspension, tyres without camber) against the 7-DOF planar
model of seed 000 (vehsim.reference.planar7) on seed 000's manoeuvres: yaw rate, ay, sideslip,
speed within 5 % normalised RMS (RMS of the difference / peak |reference|); the nominal
suspension is reported, not judged.
"""

from __future__ import annotations

import copy
import math
import time
from pathlib import Path

import numpy as np

from vehsim.linear import roll_stiffness
from vehsim.reference.planar7 import Planar7, Planar7Inputs
from vehsim.validate.harness import CheckResult, Row, manoeuvre, nrms, run_manoeuvre
from vehsim.validate.plots import plot_panels

# seed 000's manoeuvres (issue 4 check 1), as scenarios/<name>.toml defines them
CHECK1_SCENARIOS = ("step_steer_108_mu0p5", "dlc_72_mu0p8", "dlc_72_mu0p5", "accel_brake_high_mu",
                    "accel_brake_low_mu")

SIGNALS_LAT = (("yaw_rate", "yaw rate [rad/s]", 1.0), ("ay", "ay [m/s^2]", 1.0),
               ("beta", "sideslip [deg]", 180 / math.pi), ("speed", "speed [m/s]", 1.0))
SIGNALS_LONG = (("speed", "speed [m/s]", 1.0), ("ax", "ax [m/s^2]", 1.0))

MIN_COMPARED_SPEED = 2.0  # m/s: below it the models are not compared (slip singular at rest)


def roll_stiffness_share(vehicle, tyre, stiff: bool) -> float:
    """Front share of the total roll stiffness (springs and bars in series with the tyres at
    their static loads): the quasi-static lateral load-transfer split of the plant's car."""
    front, rear = roll_stiffness(vehicle, tyre, suspension_scale=1000.0 if stiff else 1.0)
    return front / (front + rear)


def compare_planar7(name: str, stiff: bool = True, share: str = "matched", plant=None):
    """Plant vs 7-DOF for one manoeuvre: {signal: NRMS}, plant result (compared span, ground-
    plane beta), reference channels. ``plant``: a (scenario, result) of
    ``run_manoeuvre(name, stiff)`` to compare again (it is not modified)."""
    m = manoeuvre(name)
    sc, res = run_manoeuvre(name, stiff) if plant is None else plant
    veh, tyre = sc.vehicle, sc.tyre
    # The car's roll on its tyres (and springs) for the 7-DOF's roll gain; its front share
    # splits the lateral transfer ("matched"), or eq 5's lr / l does ("eq5").
    kw = {"roll_stiffness": sum(roll_stiffness(veh, tyre, suspension_scale=1000.0 if stiff else 1.0))}
    if share == "matched":
        kw["lateral_share_front"] = roll_stiffness_share(veh, tyre, stiff)
    ref_model = Planar7.from_vehicle(veh, tyre, mu=m.mu, **kw)
    # A standing start: the slip of both models is singular at rest, so the 7-DOF starts
    # rolling freely at the plant's speed when the plant first reaches MIN_COMPARED_SPEED.
    k0 = 0 if m.speed_kph / 3.6 >= MIN_COMPARED_SPEED else int(np.argmax(res["speed"] >= MIN_COMPARED_SPEED))
    t0 = float(res["t"][k0])
    t = res["t"][k0:] - t0
    res = copy.copy(res)
    res.channels = {k: v[k0:] for k, v in res.channels.items()}
    res.channels["t"] = t
    grid = np.arange(0.0, m.duration - t0 + 0.0005, 0.001)
    shifted = [lambda x, f=f: f(x + t0) for f in (m.steer, m.torque, m.brake)]
    inputs = Planar7Inputs.from_functions(grid, *shifted, ref_model.params)
    # The plant's ECU acts one physics step later: shift the inputs by one step (1 ms).
    inputs = Planar7Inputs(inputs.t + sc.file.plant.dt, inputs.steer, inputs.torque, inputs.brake)
    ref = ref_model.simulate(inputs, float(res["speed"][0]), t)
    sel = np.ones_like(t, dtype=bool)
    if not m.lateral:  # stop comparing before the car stops (wheel locking at standstill)
        sel = (ref["speed"] > MIN_COMPARED_SPEED) | (t < 1.0)
        sel &= np.cumsum(~sel) == 0
    # Sideslip of the ground-plane motion: the roll rate p moves the CG (h above the ground,
    # where a car rolling on its tyres turns) sideways by -p h, a motion the planar model has
    # no degree of freedom for; the raw CG sideslip is reported as beta_cg.
    res.channels["beta_cg"] = res["beta"].copy()
    res.channels["beta"] = np.arctan2(res["vy"] + res["roll_rate"] * veh.mass.cg_height, res["vx"])
    ref["beta_cg"] = ref["beta"]
    sigs = SIGNALS_LAT if m.lateral else SIGNALS_LONG
    err = {s: nrms(res[s][sel], ref[s][sel]) for s, _, _ in sigs}
    if m.lateral:
        err["beta_cg"] = nrms(res["beta_cg"][sel], ref["beta"][sel])
    return err, sc, res, ref, sel


def check_planar7(out_dir: Path | None, quick: bool) -> CheckResult:
    t0 = time.perf_counter()
    names = list(CHECK1_SCENARIOS) if not quick else ["step_steer_108_mu0p5", "dlc_72_mu0p5", "accel_brake_high_mu"]
    rows, plots, ok = [], [], True
    measured = {}
    for name in names:
        stiff_run = run_manoeuvre(name, stiff=True)
        err, sc, res, ref, sel = compare_planar7(name, stiff=True, plant=stiff_run)
        m = manoeuvre(name)
        err_eq5 = compare_planar7(name, stiff=True, share="eq5", plant=stiff_run)[0]
        for s, v in err_eq5.items():
            rows.append(Row(f"{name}: {s} NRMS (stiff, 7-DOF with eq 5's lr/l lateral split)", v, "7-DOF", v, "reported", None))
        for s, v in err.items():
            passed = v <= 0.05 if s != "beta_cg" else None
            ok &= passed is not False
            rows.append(Row(f"{name}: {s} NRMS (stiff)", v, "7-DOF", v, "NRMS <= 0.05" if passed is not None else "reported", passed))
            measured[f"{name}.{s}.stiff"] = v
        err_n, _, res_n, _, _ = compare_planar7(name, stiff=False)
        for s, v in err_n.items():
            rows.append(Row(f"{name}: {s} NRMS (nominal suspension)", v, "7-DOF", v, "reported", None))
            measured[f"{name}.{s}.nominal"] = v
        if out_dir is not None:
            t = res["t"]
            sigs = SIGNALS_LAT if m.lateral else SIGNALS_LONG
            panels = [(lab, [("vehsim 14-DOF stiff", t[sel], res[s][sel] * k, "b-"),
                             ("vehsim 14-DOF nominal", t[sel], res_n[s][sel] * k, "g:"),
                             ("7-DOF reference", t[sel], ref[s][sel] * k, "r--")]) for s, lab, k in sigs]
            plots.append(plot_panels(out_dir / f"planar7_{name}.png", f"14-DOF vs 7-DOF: {m.description}", t, panels))
    return CheckResult("1. 14-DOF vs 7-DOF planar model (seed 000)",
                       "vehsim.reference.planar7: seed 000 eqs 1-5, 9 with the same MF tyres, solve_ivp (LSODA)",
                       "NRMS (RMS difference / peak |reference|) <= 5 % with stiff suspension; nominal reported",
                       ok, measured, rows, plots, runtime=time.perf_counter() - t0,
                       notes="The 7-DOF model's quasi-static wheel loads are seed 000 eq 5 completed with what else acts "
                             "on the car (vehsim.reference.planar7): the drag on its own line (at the CG, not at the ground: "
                             "eq 5's m ax h alone moves D h / l, 57 N at 100 km/h, onto the front axle), the tyres' Mx and My, "
                             "the wheels' spin angular momentum (gyroscopic roll moment r Iw sum omega, 55 N m in the step "
                             "steer, and Iw sum omega' in pitch) and the roll of the car on its tyres (gravity's moment "
                             "m g h phi, roll gain 1 / (1 - m g h / K)); the lateral transfer is split front:rear by the "
                             "plant car's roll-stiffness distribution (springs and bars in series with the tyres: 0.51 "
                             "front stiff, 0.63 nominal) instead of eq 5's lr/l = 0.65, which is reported alongside. In the "
                             "step steer's steady state the 7-DOF's loads are then within 1 N of the plant's (55 N without these "
                             "completions); what remains is the car's roll and pitch inertia on its tyres (transients, a degree "
                             "of freedom the planar model lacks). Sideslip is that of "
                             "the ground-plane motion (CG lateral velocity + roll rate x h); the raw CG value is beta_cg. "
                             "Manoeuvres: scenarios/<name>.toml, run once as a user runs them (their own driver on the nominal car); "
                             "the recorded steering, torque and brake demands are then the open-loop inputs of both models. "
                             "A standing start is compared from 2 m/s on (time axis from there; the reference starts free "
                             "rolling, its slip builds in about 30 ms). "
                             "Manoeuvres: "
                             + "; ".join(f"{n}: {manoeuvre(n).description}" for n in names) + ".")

