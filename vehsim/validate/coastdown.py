"""Check 5: coast-down from 100 km/h. The plant's deceleration within 2 % of drag + rolling
resistance over the effective mass (vehsim.reference.coastdown).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from vehsim.reference.coastdown import free_rolling_deceleration
from vehsim.validate.harness import CheckResult, Row, plant_run
from vehsim.validate.plots import plot_panels


def check_coastdown(out_dir: Path | None, quick: bool) -> CheckResult:
    t0 = time.perf_counter()
    dur = 3.0 if quick else 10.0
    sc, res = plant_run("seed000_ev", "dry_asphalt", 100.0, dur, "open_loop", {"rate_hz": 1000.0})
    t, vx = res["t"], res["vx"]
    rows, ok = [], True
    decel_m, decel_r, tm = [], [], []
    edges = np.arange(0.5, dur - 0.49, 0.5 if quick else 1.0)
    for a, b in zip(edges[:-1], edges[1:]):
        w = (t >= a) & (t < b)
        slope = np.polyfit(t[w], vx[w], 1)[0]
        ref = free_rolling_deceleration(sc.vehicle, sc.tyre, float(vx[w].mean()))
        decel_m.append(slope)
        decel_r.append(ref)
        tm.append(0.5 * (a + b))
    decel_m, decel_r = np.array(decel_m), np.array(decel_r)
    err = decel_m / decel_r - 1
    worst = float(np.max(np.abs(err)))
    ok = worst <= 0.02
    for k in (0, len(err) - 1):
        rows.append(Row(f"dv/dt at {vx[(t >= tm[k] - 0.25) & (t < tm[k] + 0.25)].mean() * 3.6:.1f} km/h [m/s^2]",
                        float(decel_m[k]), float(decel_r[k]), float(err[k]), "within 2 %", abs(err[k]) <= 0.02))
    rows.append(Row(f"worst relative error over {len(err)} windows", worst, 0.0, worst, "<= 0.02", ok))
    plots = []
    if out_dir is not None:
        tm_ = np.array(tm)
        panels = [("dv/dt [m/s^2]", [("vehsim (window fit)", tm_, decel_m, "bo-"),
                                     ("drag + rolling resistance (analytic)", tm_, decel_r, "r--")]),
                  ("speed [m/s]", [("vehsim", t, vx, "b-")])]
        plots.append(plot_panels(out_dir / "coastdown.png", "Coast-down from 100 km/h, seed000_ev", t, panels))
    return CheckResult("5. Coast-down from 100 km/h",
                       "analytic: m_eff dv/dt = -(0.5 rho CdA v^2 + sum |My|/Rl), m_eff = m + sum Iw/(Rl Re)",
                       "within 2 %", ok, {"worst_error": worst}, rows, plots, runtime=time.perf_counter() - t0)

