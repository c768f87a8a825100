"""The FMVSS 126 procedure run on scenarios: the SIS tests and the sine-with-dwell series as
simulations, one run directory each, and the summary (the procedure's logic, definitions and
metrics are :mod:`vehsim.manoeuvres.fmvss126`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from vehsim.manoeuvres.fmvss126 import (SIS_RATE_DEG, ProcedureResult, RunFailed, SisResult, SwdCriteria,
                                        SwdRunResult, run_procedure, sine_with_dwell_metrics, sis_angle)
from vehsim.manoeuvres.procedure import run_variant, write_summary
from vehsim.paths import resolve_scenario
from vehsim.scenario import load_scenario


def run_fmvss126(out, *, vehicle: str | None = None, sis_scenario="fmvss126_sis",
                 swd_scenario="fmvss126_swd", directions: tuple[int, ...] = (1, -1),
                 sis_repeats: int = 3, max_runs: int | None = None, overrides: dict | None = None,
                 progress=None) -> ProcedureResult:
    """The procedure on the bundled (or given) SIS and SWD scenarios, one run directory each
    under ``out`` (``sis_left_1``, ``swd_ccw_1.50A``, ...; ``out=None``: in memory) and
    ``summary.json`` / ``summary.md`` (always, failed runs included). ``vehicle`` overrides
    both scenarios' vehicle; each SIS repeat k uses seed + k (the sensors' noise differs).
    The SIS tests run both ways whatever ``directions`` (S7.6.1: A averages six tests);
    ``directions`` chooses the sine-with-dwell series. ``progress(name)`` per run. Both
    scenarios are loaded with the overrides first, so bad input fails before anything runs.
    """
    out = None if out is None else Path(out)
    base = dict(overrides or {}) | ({"vehicle": vehicle} if vehicle else {})
    sis_path, swd_path = resolve_scenario(sis_scenario), resolve_scenario(swd_scenario)
    sis_base = load_scenario(sis_path, base)          # a ConfigError: nothing runs
    load_scenario(swd_path, base)
    sis_seed = sis_base.file.seed
    names = {1: ("left", "ccw"), -1: ("right", "cw")}

    def go(path, name, extra):
        if progress is not None:
            progress(name)
        res = run_variant(path, None if out is None else out / name, base | extra)
        if not res.ok:
            f = res.failure or {}
            raise RunFailed(f"{name}: run failed at t = {f.get('time', float('nan')):.3f} s: "
                            f"{f.get('cause', 'unknown cause')}")
        return res

    def run_sis(direction: int, k: int) -> SisResult:
        name = f"sis_{names[direction][0]}_{k + 1}"
        res = go(sis_path, name, {"seed": sis_seed + k,
                                  "driver.options.steer.rate": direction * SIS_RATE_DEG})
        try:
            return sis_angle(res["driver.steering_wheel_angle"], res["ay"])
        except ValueError as exc:
            raise RunFailed(f"{name}: no A from this test: {exc}") from None

    def run_swd(amplitude: float, direction: int, a: float) -> SwdRunResult:
        name = f"swd_{names[direction][1]}_{amplitude / a:.2f}A"
        res = go(swd_path, name, {"driver.options.steer.amplitude": math.degrees(amplitude),
                                  "driver.options.steer.direction": direction,
                                  "manoeuvre.a_deg": round(math.degrees(a), 1)})
        mass = res.scenario.file.manoeuvre.gvwr or res.scenario.vehicle.mass.total
        try:
            return sine_with_dwell_metrics(
                res["t"], np.nan_to_num(res["driver.steering_wheel_angle"]), res["yaw_rate"],
                res["x"], res["y"], amplitude=amplitude, a=a,
                criteria=SwdCriteria.for_gvwr(mass))
        except ValueError as exc:
            raise RunFailed(f"{name}: cannot evaluate the run: {exc}") from None

    result = run_procedure(run_sis, run_swd, directions=directions, sis_repeats=sis_repeats,
                           max_runs=max_runs)
    if out is not None:
        title = vehicle or sis_base.vehicle.name
        write_summary(out, {"vehicle": vehicle, "sis_scenario": str(sis_path),
                            "swd_scenario": str(swd_path), "max_runs": max_runs,
                            "sis_repeats": sis_repeats} | result.as_dict(),
                      result.markdown(title))
    return result
