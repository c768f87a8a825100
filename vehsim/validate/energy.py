"""Check 6: the energy balance of a coasting, steered run within 1 % (the budget:
vehsim.reference.energy).
"""

from __future__ import annotations

import time
from pathlib import Path

from vehsim.reference.energy import energy_budget
from vehsim.validate.harness import CheckResult, Row, plant_run
from vehsim.validate.plots import plot_panels


def energy_balance(duration: float = 6.0, steer_deg: float = 40.0, omit: tuple[str, ...] = ()):
    """Coasting run of seed000_ev from 100 km/h (motors and brakes off) with a steering sine of
    ``steer_deg`` [deg]: the energy budget of its recorded channels (vehsim.reference.energy;
    ``omit`` leaves a term out) and the plant result as ``res``."""
    sc, res = plant_run("seed000_ev", "dry_asphalt", 100.0, duration, "open_loop",
                        {"rate_hz": 1000.0, "steer": {"kind": "sine", "amplitude": steer_deg, "frequency": 0.5,
                                                      "start": 0.5, "cycles": 2}})
    return energy_budget(res.channels, sc.vehicle, sc.tyre, omit) | {"res": res}


def check_energy(out_dir: Path | None, quick: bool) -> CheckResult:
    t0 = time.perf_counter()
    d = energy_balance(4.0 if quick else 6.0)
    r = d["residual"]
    rows = [Row("energy lost (E0 - E) [kJ]", float(d["lost"][-1]) / 1e3, float(d["dissipated"][-1]) / 1e3,
                r, "residual / dissipated within 1 %", abs(r) <= 0.01)]
    for k, v in d["parts"].items():
        rows.append(Row(f"work of {k} [kJ]", float(v[-1]) / 1e3, "-", None, "reported", None))
    plots = []
    if out_dir is not None:
        t = d["t"]
        panels = [("energy [kJ]", [("E0 - E (vehsim state)", t, d["lost"] / 1e3, "b-"),
                                   ("work of drag + RR + slip + dampers", t, d["dissipated"] / 1e3, "r--")]
                   + [(f"work of {k}", t, v / 1e3, ":") for k, v in d["parts"].items()]),
                  ("residual [% of dissipated]", [("residual", t[t > 0.5], 100 * (d["lost"] - d["dissipated"])[t > 0.5]
                                                   / d["dissipated"][t > 0.5], "k-")])]
        plots.append(plot_panels(out_dir / "energy.png", "Energy balance: coasting from 100 km/h with a steering sine", t, panels))
    return CheckResult("6. Energy balance (motors and brakes off)",
                       "energy of the recorded state vs the integrated power of drag, rolling resistance (My omega), "
                       "tyre slip (Fx vsx + Fy vsy + Mz (r + omega sin gamma) + Mx p) and dampers",
                       "residual within 1 % of the dissipated energy", abs(r) <= 0.01, {"residual": r}, rows, plots,
                       runtime=time.perf_counter() - t0)
