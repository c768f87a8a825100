"""Seed 002's traction-control study on the 14-DOF plant: MTTE, MFC and slip control on every
driven wheel, and ABS, each against the uncontrolled car, on the Nissan Leaf and seed000_ev.

    python scenarios/traction_study.py --out runs/traction_study [--cars seed000_ev,nissan_leaf] [--jobs 2]

Seed 002 (transfer report "Traction control for an EV") reproduced MTTE (Yin et al. 2009) on a
quarter vehicle and planned, in its section 4.1, to verify traction control on a full car:
"In each case the controller simulation will be compared to a no control case": launch from
rest with a torque that slips the wheels, fixed-steer cornering, slalom, high-to-low mu,
split mu. This study runs those cases (and full ABS braking from 100 km/h) for each car and
controller and writes:

* ``study.md``: the cases table (peak slip after the first 0.3 s and its distance from the
  tyre's optimum slip on the surface under the wheel, time and distance to 50 km/h or stopping
  distance against the friction-limited bound, traction efficiency, lateral deviation and
  heading change, yaw-rate error, torque chattering), the quarter-vehicle reproductions
  (seed 002 sections 3.3.1 and 3.3.2), the slip estimate without vehicle speed against truth,
  and the claims and targets judged holds / does not hold with their numbers;
* ``rows.json``: every row; each run's directory (metrics.json, timeseries.parquet, run.rrd).

Configurations (one tuning each, in its stack file; nothing here changes a gain):
traction: uncontrolled (pass-through), MTTE (``stacks/traction_mtte.toml``), MFC
(``stacks/traction_mfc.toml``), slip control on the slip-rate estimate
(``stacks/traction_slip.toml``); braking: locked (pass-through), threshold ABS
(``stacks/abs_threshold.toml``), slip-target ABS (``stacks/abs_slip.toml``).

Bounds (``vehsim.reference.traction_limits``, from the plant's tyre): the friction-limited
launch time to 50 km/h, the ideal stopping distance v^2 / (2 mu_peak g), the tyre's optimum
slip at each wheel's static load and the friction under it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import vehsim
from vehsim.metrics import first_crossing
from vehsim.paths import SCENARIOS_DIR, resolve_tyre
from vehsim.reference import traction_limits as tl
from vehsim.tyre.magic_formula import MagicFormulaTyre
from vehsim.vehicle import load_vehicle

WHEELS = ("fl", "fr", "rl", "rr")
CARS = ("seed000_ev", "nissan_leaf")
TRACTION = (("uncontrolled", None), ("MTTE", "traction_mtte"), ("MFC", "traction_mfc"),
            ("slip control", "traction_slip"))
BRAKING = (("locked", None), ("threshold ABS", "abs_threshold"), ("slip ABS", "abs_slip"))
# An in-wheel motor that can spin a wheel on dry asphalt: neither car's own can (seed000_ev's
# 4 x 400 N m is 0.36 g, the Leaf's 2.2 kN m on the front axle is about its grip at mu 1);
# 1250 N m is Protean's Pd18 published peak. Given to the plant and the ECU alike.
STRONG_MOTOR = {"motor": {"max_torque": 1250.0, "max_power": 75000.0}}
STEER_SWA_DEG = 60.0        # the steer input of the steerability case [deg of steering wheel]
SLIP_SPEED_FLOOR = 2.0      # m/s: the braking metric's peak-slip floor (manoeuvre.slip_speed_floor)


@dataclass(frozen=True)
class Case:
    """One manoeuvre: its base scenario, the overrides for a car (a function of the car's
    name and its full torque demand [N m]), braking or traction, and the friction its bound
    is computed on (None: no bound)."""

    name: str
    base: str
    overrides: object
    braking: bool = False
    bound_mu: float | None = None
    kw: dict = field(default_factory=dict)


def full_torque(car: str, strong: bool = False) -> float:
    v = load_vehicle(car)
    per_wheel = STRONG_MOTOR["motor"]["max_torque"] if strong else v.motor.max_torque * v.motor.gear_ratio
    return float(v.motor.wheel_mask.sum() * per_wheel)


def _torque(amplitude: float, start: float = 0.0) -> dict:
    return {"driver.options.torque": {"kind": "step", "amplitude": amplitude, "start": start}}


CASES = (
    Case("launch, dry", "launch_ice", lambda car: {
        "road": "dry_asphalt", "duration": 6.0, "vehicle_set": STRONG_MOTOR, "ecu.vehicle_set": STRONG_MOTOR,
        **_torque(full_torque(car, strong=True))}, bound_mu=1.0),
    Case("launch, ice", "launch_ice", lambda car: {
        "duration": 18.0 if car == "seed000_ev" else 30.0, **_torque(full_torque(car))}, bound_mu=0.1),
    Case("cornering, fixed steer, full torque", "launch_ice", lambda car: {
        "road": "mu_0p5", "duration": 6.0, "initial.speed_kph": 30.0,
        "driver.options.steer": {"kind": "constant", "amplitude": STEER_SWA_DEG}, **_torque(full_torque(car), 1.0)}),
    Case("slalom under torque", "launch_ice", lambda car: {
        "road": "mu_0p5", "duration": 6.0, "initial.speed_kph": 30.0,
        "driver.options.steer": {"kind": "sine", "amplitude": STEER_SWA_DEG, "frequency": 0.5, "cycles": 3.0},
        **_torque(full_torque(car), 0.5)}),
    Case("high-to-low mu under torque", "high_low_mu_under_torque", lambda car: {
        "vehicle": car, "manoeuvre.kind": "launch", "sensors.preset": "production_drive"}),
    Case("split-mu launch", "launch_ice", lambda car: {
        "road": "split_mu_dry_snow", "duration": 6.0, **_torque(full_torque(car))}),
    Case("ABS stop from 100 km/h, dry", "abs_braking_100_locked", lambda car: {}, braking=True, bound_mu=1.0),
    Case("ABS stop from 100 km/h, dry, steer at 1 s", "abs_braking_100_locked", lambda car: {
        "driver.options.steer": {"kind": "step", "amplitude": STEER_SWA_DEG, "start": 1.0, "rise_time": 0.2}},
        braking=True),
    Case("split-mu braking from 100 km/h", "abs_braking_100_locked", lambda car: {
        "road": "split_mu_dry_snow", "duration": 8.0}, braking=True),
)


def scenario_for(case: Case, car: str, stack: str | None, extra: dict | None = None):
    overrides = {"vehicle": car} | case.overrides(car) | (extra or {})
    if stack is not None:
        overrides["stack"] = stack
    return vehsim.load_scenario(SCENARIOS_DIR / f"{case.base}.toml", **overrides)


class Optimum:
    """The plant tyre's optimum slip of each wheel at the friction under it (cached by mu)."""

    def __init__(self, car: str):
        self.vehicle = load_vehicle(car)
        self.tyre = MagicFormulaTyre.from_tir(resolve_tyre(self.vehicle.wheel.tyre, self.vehicle.source))
        self._cache: dict = {}

    def slip(self, wheel: int, mu: float, braking: bool) -> float:
        key = (wheel // 2, round(mu, 3), braking)
        if key not in self._cache:
            fz = float(self.vehicle.static_wheel_loads[wheel])
            self._cache[key] = tl.longitudinal_peak(self.tyre, fz, max(mu, 0.02), braking,
                                                    self.vehicle.wheel.mu_test).slip
        return self._cache[key]


def slip_against_optimum(res, optimum: Optimum, braking: bool, t_from: float, t_to: float) -> tuple[float, list]:
    """Per wheel that carries torque: its peak |slip| after ``t_from`` against the optimum slip
    at the friction under it at that moment; returns (max |peak - optimum|, per-wheel rows)."""
    t = res["t"]
    on = (t >= t_from) & (t <= t_to)
    wheels = range(4) if braking else np.nonzero(optimum.vehicle.motor.wheel_mask)[0]
    worst, rows = 0.0, []
    for i in wheels:
        kappa = res[f"kappa_{WHEELS[i]}"][on]
        if not kappa.size:
            continue
        j = int(np.argmax(np.abs(kappa)))
        opt = optimum.slip(int(i), float(res[f"mu_road_{WHEELS[i]}"][on][j]), braking)
        gap = abs(kappa[j]) - abs(opt)
        rows.append((WHEELS[i], float(kappa[j]), opt, gap))
        worst = max(worst, abs(gap))
    return worst, rows


def row_of(case: Case, car: str, config: str, res, optimum: Optimum, bound: float) -> dict:
    m = res.metrics["metrics"]
    value = lambda k: float(m[k]["value"]) if k in m else math.nan  # noqa: E731
    t, speed = res["t"], res["speed"]
    start = value("t_brake") if case.braking else value("t_start")
    settle = start + 0.3
    end = value("t_stop") if case.braking else start + value("time_to_target_speed")
    end = end if math.isfinite(end) else float(t[-1])
    if case.braking:        # as the metric: while the car is faster than walking pace (ABS hands over)
        slow = first_crossing(t, speed, SLIP_SPEED_FLOOR, t_from=start, rising=False)
        end = min(end, slow) if math.isfinite(slow) else end
    gap, per_wheel = slip_against_optimum(res, optimum, case.braking, settle, end)
    # the same above walking pace: where the slip sensors can resolve a slip of a few hundredths
    fast = settle if case.braking else max(settle, first_crossing(t, speed, SLIP_SPEED_FLOOR, t_from=start))
    gap_fast, _ = slip_against_optimum(res, optimum, case.braking, fast, end) if math.isfinite(fast) else (math.nan, [])
    driven = optimum.vehicle.motor.wheel_mask > 0
    chatter = [value(f"chattering_cmd_torque_{w}") for w, d in zip(WHEELS, driven) if d or case.braking]
    key = "stopping_distance" if case.braking else "time_to_target_speed"
    row = {"case": case.name, "car": car, "config": config, "status": res.status,
           "peak_slip": value("peak_slip"), "slip_gap_to_optimum": gap, "slip_gap_above_2_m_s": gap_fast,
           "per_wheel": per_wheel,
           key: value(key), "bound": bound,
           "to_bound": value(key) / bound if math.isfinite(bound) else math.nan,
           "distance_to_target_speed": value("distance_to_target_speed"),
           "traction_efficiency": value("traction_efficiency"),
           "lateral_deviation": value("lateral_deviation"), "heading_change": value("heading_change"),
           "yaw_rate_error_rms": value("yaw_rate_error_rms"),
           "torque_chattering": float(np.nanmean(chatter)) if chatter else math.nan,
           "real_time_factor": float(res.metrics["real_time_factor"]["value"]),
           "compute_us": {k[4:-16]: float(v["value"]) for k, v in m.items() if k.endswith("_compute_us_mean")}}
    if "steer at" in case.name:
        row["yaw_gain"] = steer_following(res, 1.5, end - 0.3)
    return row


def steer_following(res, t0: float, t1: float) -> float:
    """Mean yaw rate over the friction-bounded reference's (``yaw_rate_ref``) in [t0, t1]:
    1 when the car turns as the driver steers it, 0 when it slides straight on."""
    t = res["t"]
    on = (t >= t0) & (t <= t1) & np.isfinite(res["yaw_rate_ref"])
    if np.count_nonzero(on) < 10:
        return math.nan
    return float(np.mean(res["yaw_rate"][on]) / np.mean(res["yaw_rate_ref"][on]))


def bound_of(case: Case, car: str, optimum: Optimum) -> float:
    if case.bound_mu is None:
        return math.nan
    v = load_vehicle(car, STRONG_MOTOR) if case.name == "launch, dry" else optimum.vehicle
    if case.braking:
        return tl.ideal_stopping_distance(100.0 / 3.6, tl.braking_peak_friction(v, optimum.tyre, case.bound_mu))
    return tl.friction_limited_launch(v, optimum.tyre, case.bound_mu).time


def _one(job):
    case_index, car, config, stack, where = job
    case = CASES[case_index]
    res = vehsim.run(scenario_for(case, car, stack), Path(where))
    optimum = Optimum(car)
    return row_of(case, car, config, res, optimum, bound_of(case, car, optimum))


def run_cases(out: Path, cars, jobs: int) -> list[dict]:
    work = []
    for i, case in enumerate(CASES):
        for car in cars:
            for config, stack in (BRAKING if case.braking else TRACTION):
                where = out / car / _slug(case.name) / _slug(config)
                work.append((i, car, config, stack, str(where)))
    if jobs <= 1:
        rows = [_one(w) for w in work]
    else:
        with ProcessPoolExecutor(jobs) as pool:
            rows = list(pool.map(_one, work))
    for r in rows:
        print(f"{r['car']} | {r['case']} | {r['config']}: peak slip {r['peak_slip']:.3f}, "
              f"gap {r['slip_gap_to_optimum']:.3f}, {r['status']}", flush=True)
    return rows


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in text.lower()).strip("_").replace("__", "_")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/traction_study"))
    ap.add_argument("--cars", default=",".join(CARS))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--reuse-cases", action="store_true",
                    help="take the cases' rows from OUT/cases.json (a previous run) instead of running them")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    from traction_study_report import estimator_runs, quarter_car_runs, report  # noqa: PLC0415
    saved = args.out / "cases.json"
    if args.reuse_cases:
        rows = json.loads(saved.read_text())
    else:
        rows = run_cases(args.out, args.cars.split(","), args.jobs)
        saved.write_text(json.dumps(rows, indent=1, default=float))
    quarter = quarter_car_runs(args.out / "quarter_car")
    estimate = estimator_runs(args.out / "slip_estimate")
    (args.out / "rows.json").write_text(json.dumps({"cases": rows, "quarter_car": quarter,
                                                   "slip_estimate": estimate}, indent=1, default=float))
    text = report(rows, quarter, estimate)
    (args.out / "study.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent))
    sys.exit(main())
