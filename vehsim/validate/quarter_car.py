"""Check 2: the quarter car. ``quarter_car_ref`` over a sinusoidal road, the front-left corner's
sprung point vs seed 002's quarter car (vehsim.reference.quarter_car): body resonance
1.05 +/- 0.05 Hz, wheel hop (|zu/z0| peak) 11.2 +/- 0.6 Hz, |zs/z0| within 5 % up to 15 Hz.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from vehsim.reference.quarter_car import QuarterCar
from vehsim.validate.harness import CheckResult, Row, plant_run
from vehsim.validate.plots import plot_quarter_car
from vehsim.vehicle import WHEELS, load_vehicle

QC_AMPLITUDE = 0.005  # m, road sine amplitude (5 mm: linear range, far from the stops)
# m/s, constant forward speed; road frequency f = QC_SPEED / wavelength. High, because the
# road normal tilts with the bump slope (2 pi a f / v): the tyre force along it has a
# longitudinal part at the ground that pitches the body, a coupling of the real 14-DOF car
# the quarter car lacks (front/rear corners differ by about +/-5 % at the body resonance at
# 15 m/s, +/-3 % at 30 m/s, halving again at 60 m/s).
QC_SPEED = 60.0


def quarter_car_point(f_hz: float, quick: bool = False, speed: float | None = None) -> dict:
    """Drive quarter_car_ref straight at QC_SPEED over sine bumps of wavelength QC_SPEED / f
    on both sides and measure, at each corner, the sprung-mass displacement above the wheel
    (the body point at the wheel's x, y) and the wheel centre, against the road under that
    wheel. With the vehicle's dynamic-index-1 roll and pitch inertias the corners are
    decoupled, so each corner is seed 002's quarter car whatever the road does under the
    other wheels (the rear wheels see the road wheelbase / QC_SPEED later). Returns
    |zs/z0|, |zu/z0| of the front-left corner (``zs``, ``zu``) and of every corner
    (``zs_all``)."""
    veh = load_vehicle("quarter_car_ref")
    v = QC_SPEED if speed is None else float(speed)
    lam = v / f_hz
    settle = 4.0 if not quick else 3.0
    periods = max(4, int(math.ceil(2.0 * f_hz)))
    duration = 0.5 + settle + periods / f_hz
    x_start = veh.mass.cg_to_front_axle + v * 0.5   # the front wheels reach the bumps at 0.5 s
    road = {"name": "qc_sine", "friction": {"base": 1.0},
            "height": {"kind": "sine_bumps", "amplitude": QC_AMPLITUDE, "wavelength": lam,
                       "x_start": x_start, "x_end": x_start + lam * math.ceil((v * duration + 10) / lam),
                       "side": "both"}}
    # Free coasting: the test tyre has no rolling resistance and quarter_car_ref no drag, so
    # the car keeps its speed with no drive torque (a speed hold would put its torque
    # fluctuations, Fx at the ground, into the body's pitch).
    drv = {"rate_hz": 1000.0}
    sc, res = plant_run("quarter_car_ref", road, v * 3.6, duration, "open_loop", drv)
    t, x = res["t"], res["x"]
    mu = veh.unsprung_masses
    q = np.column_stack([res[f"susp_travel_{w}"] for w in WHEELS])
    # Sprung-mass CG heave: the total CG less the unsprung masses' travel relative to the
    # body (the corners are symmetric about the CG, so pitch and roll drop out of the sum).
    zs_cg = res["z"] - (q * mu).sum(axis=1) / veh.mass.total
    # Body point above each wheel: R[2, :] . (x_i, y_i, 0) with R[2, 0] = -sin(pitch),
    # R[2, 1] = cos(pitch) sin(roll) (pitch + nose down, roll + right side down).
    xy = veh.wheel_xy
    r20 = -np.sin(res["pitch"])
    r21 = np.cos(res["pitch"]) * np.sin(res["roll"])
    zs = zs_cg[:, None] + r20[:, None] * xy[None, :, 0] + r21[:, None] * xy[None, :, 1]
    zu = zs + q
    sel = t >= duration - periods / f_hz
    # the frequency the car actually saw: measured mean speed / wavelength
    v_run = float(np.mean(res["vx"][sel]))
    out = {"f": v_run / lam, "f_nominal": f_hz, "speed": v_run, "wavelength": lam, "zs_all": [], "zu_all": []}
    for i in range(4):
        # road phase under wheel i (its x = x_cg + x_i on a straight run)
        theta = 2 * math.pi * (x[sel] + xy[i, 0] - x_start) / lam
        basis = np.column_stack([np.cos(theta), np.sin(theta), np.ones_like(theta), t[sel] - t[sel].mean()])
        for key, sig in (("zs_all", zs[sel, i]), ("zu_all", zu[sel, i])):
            c, *_ = np.linalg.lstsq(basis, sig, rcond=None)
            out[key].append(math.hypot(c[0], c[1]) / QC_AMPLITUDE)
    out["zs"], out["zu"] = out["zs_all"][0], out["zu_all"][0]
    return out


def _peak_fit(f, a, lo, hi):
    """Frequency of the maximum of a sampled curve inside [lo, hi] (parabola through the
    highest sample and its neighbours in log-frequency)."""
    f, a = np.asarray(f), np.asarray(a)
    idx = np.where((f >= lo) & (f <= hi))[0]
    k = idx[np.argmax(a[idx])]
    if k == 0 or k == len(f) - 1:
        return float(f[k])
    x = np.log(f[k - 1:k + 2])
    c = np.polyfit(x, a[k - 1:k + 2], 2)
    return float(np.exp(-c[1] / (2 * c[0]))) if c[0] < 0 else float(f[k])


def check_quarter_car(out_dir: Path | None, quick: bool) -> CheckResult:
    t0 = time.perf_counter()
    qc = QuarterCar.seed002()
    if quick:
        freqs = [0.5, 0.9, 1.0, 1.05, 1.1, 1.2, 2.0, 5.0, 9.0, 10.0, 10.5, 11.0, 11.5, 12.0, 15.0]
    else:
        freqs = sorted(set([0.5, 0.7, 0.8, 0.9, 0.95, 1.0, 1.025, 1.05, 1.075, 1.1, 1.15, 1.2, 1.3, 1.5,
                            2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 9.5, 10.0, 10.25, 10.5, 10.75, 11.0,
                            11.25, 11.5, 12.0, 12.5, 13.0, 14.0, 15.0, 17.0, 20.0]))
    pts = [quarter_car_point(f, quick) for f in freqs]
    f = np.array([p["f"] for p in pts])  # measured: mean speed / wavelength
    zs = np.array([p["zs"] for p in pts])
    zu = np.array([p["zu"] for p in pts])
    ref = np.abs(qc.sprung_response(f))
    ratio = zs / ref - 1.0
    upto = f <= 15.0
    worst = float(np.max(np.abs(ratio[upto])))
    body = _peak_fit(f, zs, 0.5, 2.0)
    hop = _peak_fit(f, zs, 9.0, 13.0)
    hop_u = _peak_fit(f, zu, 9.0, 13.0)
    rows = [Row("body resonance [Hz] (peak of |zs/z0|)", body, 1.05, body - 1.05, "1.05 +/- 0.05 Hz", abs(body - 1.05) <= 0.05),
            Row("wheel-hop resonance [Hz] (peak of |zu/z0|, seed eq 3.18's tyre resonance)", hop_u, 11.2, hop_u - 11.2,
                "11.2 +/- 0.6 Hz", abs(hop_u - 11.2) <= 0.6),
            Row("wheel-hop bump of |zs/z0| [Hz] (vehsim / reference model)", hop, f"{qc.peak(9.0, 13.0):.3f}",
                hop - qc.peak(9.0, 13.0), "reported (the model's own bump is below 10.6 Hz)", None),
            Row("max | |zs/z0| / reference - 1 |, f <= 15 Hz", worst, 0.0, worst, "<= 0.05", worst <= 0.05),
            Row("reference: body peak, wheel-hop bump of |zs/z0| [Hz]", qc.peak(0.5, 2.0), f"{qc.peak(9.0, 13.0):.3f}", None, "-", None),
            Row("wheel hop of |zu/z0| [Hz] (vehsim / reference model)", hop_u, f"{qc.peak(9.0, 13.0, unsprung=True):.3f}", None, "reported", None),
            Row("seed 002 figures: f_d (eqs 3.14-3.17), sqrt(Ku/Mu)/2pi (eq 3.18) [Hz]", qc.body_damped_frequency,
                f"{qc.tyre_frequency:.3f}", None, "-", None)]
    plots = []
    if out_dir is not None:
        plots.append(plot_quarter_car(out_dir / "quarter_car.png", qc, f, zs, zu, ratio))
    ok = all(r.passed for r in rows if r.passed is not None)
    return CheckResult("2. Quarter car frequency response (seed 002 section 3.2.2)",
                       "vehsim.reference.quarter_car: seed 002 eqs 3.10-3.11, table 3.3 (analytic)",
                       "body 1.05 +/- 0.05 Hz, wheel hop 11.2 +/- 0.6 Hz, magnitude within 5 % to 15 Hz",
                       ok, {"body_hz": body, "hop_hz": hop, "max_mag_error": worst}, rows, plots,
                       notes=f"{len(freqs)} frequencies, road amplitude {QC_AMPLITUDE * 1000:g} mm, coasting at "
                             f"{QC_SPEED:g} m/s, wavelength = speed / f, both sides; front-left corner: sprung-mass point "
                             "above the wheel vs the road under it (frequency from the measured mean speed). The corners "
                             "decouple through the dynamic-index-1 roll and pitch inertias of quarter_car_ref; its tyre is "
                             "a linear undamped spring with a constant rolling radius and no rolling resistance, as in the "
                             "seed. The wheel-hop resonance is judged on |zu/z0| (seed eq 3.18, sqrt(Ku/Mu)/2 pi): the "
                             "seed model's own bump of |zs/z0| lies at 10.63 Hz, just outside 11.2 +/- 0.6 Hz.",
                       runtime=time.perf_counter() - t0)


