"""Check 3: 0-60 mph of the Tesla Roadster and the Nissan Leaf (seed 002 section 3.2.3), built
from published data, within 5 % of the published range; the plant within 3 % of an independent
1-D launch model (vehsim.reference.launch) on the same inputs. Seed 002's own inputs are
reported (see ACCEL_NOTES).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from vehsim.metrics import first_crossing
from vehsim.reference.launch import MPH, rigid_wheel_launch
from vehsim.validate.harness import CheckResult, Row, launch_run, vehicle_and_tyre
from vehsim.validate.plots import plot_launches
from vehsim.vehicle import WHEELS, load_vehicle


@dataclass(frozen=True)
class PublishedLaunch:
    """A published acceleration test: split times [s] to speeds [mph], with its source."""

    source: str
    splits: dict[float, float]


@dataclass(frozen=True)
class LaunchCase:
    """One car's 0-60 mph check: the driver's torque ramp (seed 002's, ``ramp_time`` [s]) to the
    motor's peak torque at the wheels, published tests, and the seed's own inputs for the report.

    ``identify_from``: (test index, speed [mph]) whose published time identifies the wheel power
    [W] (the constant-power limit of the motors, summed over the driven wheels); None: the
    vehicle file's published motor envelope is used as it is."""

    vehicle: str
    tests: tuple[PublishedLaunch, ...]
    seed_options: dict
    seed_label: str
    identify_from: tuple[int, float] | None = None
    ramp_time: float = 1.0
    variants: tuple = ()   # (label, vehicle_set, driver options, reference 0-60 [s]): reported


LAUNCH_CASES = (
    LaunchCase("tesla_roadster",
               (PublishedLaunch("Tesla Motors 2011 (Roadster 2.5)", {60.0: 3.9}),
                PublishedLaunch("Car and Driver, Robinson 2009", {60.0: 3.7})),
               {"torque": 2750.0}, "seed 002 table 3.4 sim 4: ramp to 2750 N m",
               variants=(("with a 75 kg driver (curb mass 1235 + 75 kg)",
                          {"mass": {"total": 1310.0, "sprung": 1150.0}}, {}, 3.9),
                         ("Roadster 2.5 Sport envelope (400 N m x 8.27 = 3308 N m, 215 kW) vs its 3.7 s",
                          {"motor": {"max_torque": 1654.0}}, {"torque": 3308.0}, 3.7))),
    LaunchCase("nissan_leaf",
               (PublishedLaunch("Car and Driver, December 2010", {60.0: 10.0, 80.0: 18.7}),
                PublishedLaunch("Edmunds, April 2011", {30.0: 3.4, 45.0: 6.1, 60.0: 10.2, 75.0: 16.4}),
                PublishedLaunch("Consumer Reports, November 2011", {60.0: 10.3})),
               {"torque": 2220.0, "power_slope": 1700.0, "power_offset": 31000.0},
               "seed 002 table 3.5 sim 3: ramp to 2220 N m, P = 1.7 Vw + 31 kW",
               identify_from=(0, 80.0)),
)
ACCEL_BAND = (60.0, 0.05)  # the check: 0-60 mph within 5 % of the range of the first two tests


def split_time(t: np.ndarray, speed: np.ndarray, target: float) -> float:
    """First time [s] ``speed`` reaches ``target`` [m/s], interpolated; inf if never."""
    tc = first_crossing(t, speed, target)
    return tc if math.isfinite(tc) else math.inf


def launch_reference(vehicle: str, options: dict, wheel_power: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The independent 1-D launch model (vehsim.reference.launch) of the vehicle file ``vehicle``
    on its own tyre, to 60 mph with the launch driver's ``options``: (t [s], v [m/s])."""
    veh, tyre = vehicle_and_tyre(vehicle)
    return rigid_wheel_launch(veh, tyre, options, wheel_power)


def ramp_to_peak(case: LaunchCase) -> dict:
    """The driver options of ``case``: seed 002's ramp to the motors' peak torque at the wheels."""
    motor = load_vehicle(case.vehicle).motor
    return {"torque": motor.max_torque * float(motor.wheel_mask.sum()), "ramp_time": case.ramp_time}


def launch_duration(case: LaunchCase) -> float:
    """Run length [s] of ``case``'s launches: 1.3 x its slowest published split."""
    return max(max(p.splits.values()) for p in case.tests) * 1.3


def identify_wheel_power(case: LaunchCase, quick: bool):
    """The wheel power [W] with which the plant matches the published time of
    ``case.identify_from`` (brentq on the plant); returns (power, residual [s], the plant
    result at that power, ``launch_duration(case)`` long)."""
    test, mph = case.identify_from
    target = case.tests[test].splits[mph]
    opts = ramp_to_peak(case)
    last: dict = {}   # the latest evaluation only (a run is tens of MB)

    def residual(p):
        if last.get("power") != p:
            last.update(power=p, result=launch_run(case.vehicle, opts, launch_duration(case), wheel_power=p)[1])
        return split_time(last["result"]["t"], last["result"]["speed"], mph * MPH) - target

    p = brentq(residual, 30e3, 150e3, xtol=500.0 if quick else 50.0)
    resid = residual(p)   # a new run only if brentq's last evaluation was elsewhere
    return p, resid, last["result"]


def _launch_case(case: LaunchCase, quick: bool) -> tuple[list[Row], float, tuple]:
    """The rows of one car, its 0-60 mph time [s] and its curves for :func:`plot_launches`."""
    rows = []
    band_mph, band_tol = ACCEL_BAND
    veh = load_vehicle(case.vehicle)
    n = int(veh.motor.wheel_mask.sum())
    opts = ramp_to_peak(case)
    power, res = None, None
    dur = launch_duration(case)
    if case.identify_from is not None:
        power, resid, res = identify_wheel_power(case, quick)
        src = case.tests[case.identify_from[0]]
        rows.append(Row(f"{case.vehicle} wheel power identified from {src.source} "
                        f"0-{case.identify_from[1]:g} mph = {src.splits[case.identify_from[1]]} s [kW]",
                        power / 1e3, f"rated {veh.motor.max_power * n / 1e3:g} kW", power / (veh.motor.max_power * n) - 1,
                        f"reported (time residual {resid:+.3f} s)", None))
    if res is None:
        _, res = launch_run(case.vehicle, opts, dur)
    t60 = split_time(res["t"], res["speed"], band_mph * MPH)
    published = [p.splits[band_mph] for p in case.tests[:2]]
    lo, hi = (1 - band_tol) * min(published), (1 + band_tol) * max(published)
    label = (f"published motor envelope, {opts['torque']:.0f} N m / {veh.motor.max_power * n / 1e3:g} kW at the wheels"
             if power is None else f"{opts['torque']:.0f} N m, identified {power / 1e3:.1f} kW at the wheels")
    rows.append(Row(f"{case.vehicle} 0-60 mph [s] ({label}; ramp {case.ramp_time:g} s)", t60,
                    " / ".join(f"{p.splits[band_mph]}" for p in case.tests[:2]),
                    t60 / (sum(published) / 2) - 1, f"[{lo:.3f}, {hi:.3f}] s (5 % about the published range)",
                    lo <= t60 <= hi))
    for p in case.tests:
        for mph, tp in sorted(p.splits.items()):
            if (mph == band_mph and p in case.tests[:2]) or (case.identify_from and p is case.tests[case.identify_from[0]]
                                                             and mph == case.identify_from[1]):
                continue
            ts = split_time(res["t"], res["speed"], mph * MPH)
            rows.append(Row(f"{case.vehicle} 0-{mph:g} mph [s] vs {p.source}", ts, tp, ts / tp - 1, "reported", None))
    tr, vr = launch_reference(case.vehicle, opts, power)
    t1d = float(tr[-1])
    rows.append(Row(f"{case.vehicle} 0-60 mph vs independent 1-D model (seed 002 eqs 3.12-3.13, rigid wheels, same inputs) [s]",
                    t60, t1d, t60 / t1d - 1, "3 %", abs(t60 / t1d - 1) <= 0.03))
    moving = res["vx"] > 1.0
    rows.append(Row(f"{case.vehicle} max slip of driven wheels once moving (vx > 1 m/s) [-]",
                    float(max(np.max(res[f"kappa_{w}"][moving]) for w in WHEELS)), "-", None,
                    "reported", None))
    for label, vset, drv, ref in case.variants:
        _, res_v = launch_run(case.vehicle, dict(opts, **drv), dur, vehicle_set=vset)
        tv = split_time(res_v["t"], res_v["speed"], band_mph * MPH)
        rows.append(Row(f"{case.vehicle} 0-60 mph, {label} [s]", tv, ref, tv / ref - 1, "reported (sensitivity)", None))
    if power is not None:
        _, res_r = launch_run(case.vehicle, opts, dur)
        tr60 = split_time(res_r["t"], res_r["speed"], band_mph * MPH)
        rows.append(Row(f"{case.vehicle} 0-60 mph with the rated envelope, {veh.motor.max_power * n / 1e3:g} kW "
                        "at the wheels (no driveline loss) [s]", tr60, " / ".join(f"{p}" for p in published),
                        tr60 / (sum(published) / 2) - 1, "reported (see notes)", None))
    # the seed's own inputs, as its tables give them, on the published car
    seed_opts = dict(case.seed_options, ramp_time=case.ramp_time)
    _, res_s = launch_run(case.vehicle, seed_opts, dur)
    ts60 = split_time(res_s["t"], res_s["speed"], band_mph * MPH)
    tr_s, _ = launch_reference(case.vehicle, seed_opts)
    rows.append(Row(f"{case.vehicle} 0-60 mph with {case.seed_label} [s] (1-D model: {tr_s[-1]:.2f} s)", ts60,
                    " / ".join(f"{p}" for p in published), ts60 / (sum(published) / 2) - 1,
                    "reported (see notes)", None))
    for p in case.tests:
        if 30.0 in p.splits:  # where the seed's inputs fall short: the start
            ts30 = split_time(res_s["t"], res_s["speed"], 30.0 * MPH)
            rows.append(Row(f"{case.vehicle} 0-30 mph with {case.seed_label} [s] vs {p.source}", ts30,
                            p.splits[30.0], ts30 / p.splits[30.0] - 1, "reported (see notes)", None))
    return rows, t60, (case, res, res_s, tr, vr, t60, power)


def check_acceleration(out_dir: Path | None, quick: bool) -> CheckResult:
    t0 = time.perf_counter()
    rows, measured, curves = [], {}, []
    for case in LAUNCH_CASES:
        case_rows, measured[case.vehicle], curve = _launch_case(case, quick)
        rows += case_rows
        curves.append(curve)
    if out_dir is not None:
        plots = [plot_launches(out_dir / "acceleration.png", curves)]
    else:
        plots = []
    names = " / ".join(" / ".join(f"{p.splits.get(60.0, '-')} s ({p.source})" for p in c.tests) for c in LAUNCH_CASES)
    return CheckResult("3. 0-60 mph acceleration runs (seed 002 section 3.2.3)",
                       f"published 0-60 mph: {names}",
                       "0-60 mph within 5 % of the range of the first two published times; plant within 3 % of the 1-D model",
                       all(r.passed for r in rows if r.passed is not None), measured, rows, plots,
                       notes=ACCEL_NOTES, runtime=time.perf_counter() - t0)


ACCEL_NOTES = (
    "Both cars are built from published data (models/vehicles/tesla_roadster.toml, nissan_leaf.toml, with "
    "sources): curb mass, wheelbase and weight split, tyre size, Cd A, and the motor envelope at the wheels "
    "(peak torque x reduction ratio, peak power). The driver ramps the torque demand to the motors' peak over "
    "1 s, seed 002's launch (table 3.4 sim 4). Roadster: the published envelope (370 N m x 8.27 = 3060 N m, "
    "215 kW) is used as it is. Leaf: the rated 80 kW is more than the 2011 Leaf delivers at its wheels in a "
    "test (lossless, 80 kW gives 0-60 mph about 8 % quick, as seed 002's sim 2 found it '15 %' quick), and no driveline "
    "efficiency is published, so the wheel power is identified from one published figure (Car and Driver's "
    "0-80 mph, 18.7 s) and the check predicts the 0-60 mph times of three tests and Edmunds' other splits. "
    "Seed 002's own inputs are reported, not judged: its 2750 N m and 2220 N m are wheel torques of a quarter "
    "vehicle with r = 0.25 m (table 3.3), about 11 kN and 8.9 kN of drive force, against 8.7 kN and 7.0 kN at "
    "the published radii; and its power line P = 1.7 Vw + 31 kW was fitted over 10-45 m/s and is too low below "
    "that (see its 0-30 mph row). On those inputs the plant and the "
    "independent 1-D model agree as closely as on the published ones, so the difference lies in the inputs. "
    "Test conditions: both cars carry their published curb mass and no driver (the Leaf's 1525 kg is seed "
    "002's figure and Edmunds' curb weight). Magazine tests carry a driver, and Car and Driver's times start "
    "after a 1-ft rollout (a few tenths of a second off a standing start); the two work in opposite "
    "directions and neither is modelled. The Roadster's sensitivity rows show the first: with a 75 kg driver "
    "it runs 0-60 mph in about 4.2 s, outside the band. The Leaf's identified wheel power absorbs the test's "
    "conditions, since it is identified from a test run."
)

