"""Tyre-force virtual sensing study (seed 004): the joint state / cornering-stiffness EKF and
its baselines against the plant's true tyre forces, sideslip and tyre stiffness.

    python scenarios/tyre_force_study.py --out runs/tyre_force_study [--seeds 3]

Estimators (scenarios/stacks/tyre_forces_variants.toml, all in each run, one tuning each):
``ekf`` (the tuning of scenarios/stacks/tyre_forces.toml), ``seed_q`` (the seed's process
noise as published), ``fixed`` (no parameter estimation), ``no_ay`` (no lateral
acceleration: the wheel speeds and the yaw rate) and ``planar`` (the richer planar model).

Cases on evoque_ev (rear motors, equal torque):

* daily driving (``evoque_daily_driving``: sine and random steer, 38-79 km/h, |ay| < 2.8 m/s^2);
* the same with the ECU's tyre 20 % soft in cornering (LKY 0.8 in a copy of its .tir): do the
  stiffnesses learn the truth from a wrong prior?
* the same with the ECU's mass 10 % high and the production sensor preset (K sensor seeds);
* the same with the plant's tyres blind to camber (``plant.tyre_camber = false``): the plant's
  effective axle stiffness is then its tyres' linear stiffness at the current load, so the
  estimate can be checked against it without the camber the body roll gives;
* the ISO 3888-1 double lane change at 80 km/h (``evoque_dlc_80``), nominal and with the ECU
  mass 10 % high and production sensors (K seeds).

A consumer of the sideslip: the friction estimators of seed 000 (AUKF, IMM-AUKF) on
seed000_ev's lateral cases (DLC 72 km/h on mu 0.8 and 0.5, split-mu DLC at 60 km/h), with the
EKF's lateral velocity (scenarios/stacks/friction_with_ekf_sideslip.toml) and with their own
complementary vy filter, in one run each: RMS error of vy and of mu per wheel. (The yaw
controllers' stacks, scenarios/stacks/yaw_*.toml, take the sideslip from the planar model.)

Metrics (``vehsim.reference.tyre_forces``, from 5 s on in the daily runs, from 1 s in the
DLC, whose first lane change starts at 2.5 s): sideslip RMS and max error [deg], per-axle Fy
and per-wheel Fx RMSE [N], NRMSE (RMSE / range of the truth) and relative RMSE (RMSE / RMS of
the truth), and the
cornering stiffnesses over the second half of the run against the plant tyre's linear
stiffness at the current loads. The issue's targets in the mild run (Fy and Fx NRMSE < 10 %,
sideslip RMS < 0.3 deg) and seed 004's claims ("the reference signals are closely tracked" for
Fx; "despite a small mismatch the reference is tracked well" for the per-axle Fy) are judged
on the ``ekf`` estimator. Writes a run directory per case and seed, summary.md and
summary.json.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import vehsim
from vehsim.channels import WHEEL_SUFFIXES
from vehsim.output import markdown_table
from vehsim.paths import MODELS_DIR, SCENARIOS_DIR
from vehsim.reference.tyre_forces import tyre_force_errors
from vehsim.tyre.tir_write import write_tir

STACK = "tyre_forces_variants"
ESTIMATORS = ("ekf", "seed_q", "fixed", "no_ay", "planar")
TARGETS = {"fy_nrmse": 0.10, "fx_nrmse": 0.10, "beta_rms_deg": 0.3}   # the issue's, mild run
PRODUCTION = {"sensors.preset": "production", "ecu.mass_scale": 1.1}


# from when each run is scored [s]: the daily run's filter start-up is out by 5 s (its steer
# starts at 2 s); the DLC's first lane change starts at about 2.5 s, after 1 s of settling
START = {"evoque_daily_driving": 5.0, "evoque_dlc_80": 1.0}


def cases(soft_tyre: Path) -> tuple[tuple[str, str, dict, bool], ...]:
    """(label, scenario, overrides, over sensor seeds)."""
    return (("daily driving", "evoque_daily_driving", {}, False),
            ("daily, ECU tyre 20 % soft", "evoque_daily_driving", {"ecu.tyre": str(soft_tyre)}, False),
            ("daily, ECU mass +10 %, production sensors", "evoque_daily_driving", PRODUCTION, True),
            ("daily, plant tyres without camber", "evoque_daily_driving", {"plant.tyre_camber": False}, False),
            ("DLC 80 km/h", "evoque_dlc_80", {}, False),
            ("DLC 80 km/h, ECU mass +10 %, production sensors", "evoque_dlc_80", PRODUCTION, True))


def soft_tyre_file(out: Path) -> Path:
    """A copy of evoque_ev's tyre with LKY = 0.8 (20 % less cornering stiffness)."""
    return write_tir(MODELS_DIR / "tyres" / "suv_235_55R19.tir", {"LKY": 0.8}, out / "ecu_tyre_lky_0p8.tir")


def run_case(out: Path, k: int, label: str, name: str, overrides: dict, seed: int) -> dict:
    scenario = vehsim.load_scenario(SCENARIOS_DIR / f"{name}.toml", stack=STACK, seed=seed, **overrides)
    res = vehsim.run(scenario, out / f"{k}_{name}_s{seed}")
    errors = {pid: tyre_force_errors(res, pid, start=START[name]) for pid in ESTIMATORS}
    t = res["t"] >= START[name]
    return {"case": label, "scenario": name, "seed": seed, "status": res.status, "errors": errors,
            "speed_kph": [float(np.min(res["speed"][t]) * 3.6), float(np.max(res["speed"][t]) * 3.6)],
            "ay_max": float(np.max(np.abs(res["ay"][t]))),
            "compute_us_mean": {pid: res.ecu_timing[pid]["compute_us_mean"] for pid in ESTIMATORS}}


CONSUMER_CASES = (("DLC 72 km/h, mu 0.8", "dlc_72_mu0p8"), ("DLC 72 km/h, mu 0.5", "dlc_72_mu0p5"),
                  ("split-mu DLC 60 km/h", "split_mu_dlc_60"))
CONSUMERS = (("AUKF", "aukf", "aukf_ekf"), ("IMM-AUKF", "imm", "imm_ekf"))


def consumer_rows(out: Path) -> list[dict]:
    """The friction estimators with their own vy and with the EKF's (module docstring)."""
    rows = []
    for label, name in CONSUMER_CASES:
        sc = vehsim.load_scenario(SCENARIOS_DIR / f"{name}.toml", stack="friction_with_ekf_sideslip")
        res = vehsim.run(sc, out / f"consumer_{name}")
        t = res["t"] >= 1.0

        def rms(a, b):
            return float(np.sqrt(np.mean((res[a][t] - res[b][t]) ** 2)))
        row = {"case": label, "status": res.status, "vy_rms": {"own": rms("est.aukf.vy", "vy"), "ekf": rms("est.ekf.vy", "vy")}}
        for _, own, ekf in CONSUMERS:
            row[own] = float(np.mean([rms(f"est.{own}.mu_{w}", f"mu_road_{w}") for w in WHEEL_SUFFIXES]))
            row[ekf] = float(np.mean([rms(f"est.{ekf}.mu_{w}", f"mu_road_{w}") for w in WHEEL_SUFFIXES]))
        rows.append(row)
        print(f"consumer {label}: vy RMS own {row['vy_rms']['own']:.3f} ekf {row['vy_rms']['ekf']:.3f} m/s", flush=True)
    return rows


def consumer_table(rows: list[dict]) -> str:
    head = ["case", "vy RMS error own / EKF [m/s]"] + [f"{n} mu RMS error own / with EKF vy" for n, _, _ in CONSUMERS]
    body = [[r["case"], f"{r['vy_rms']['own']:.3f} / {r['vy_rms']['ekf']:.3f}"] +
            [f"{r[own]:.3f} / {r[ekf]:.3f}" for _, own, ekf in CONSUMERS] for r in rows]
    return markdown_table(head, body)


def mean(rows: list[dict], label: str, getter) -> float:
    return float(np.mean([getter(r) for r in rows if r["case"] == label]))


def estimator_table(rows: list[dict]) -> str:
    head = ["case", "estimator", "beta RMS [deg]", "beta max error [deg]", "Fy front NRMSE / rel. RMSE",
            "Fy rear NRMSE / rel. RMSE", "c front est / ref [kN/rad]", "c rear est / ref [kN/rad]"]
    body = []
    for label in dict.fromkeys(r["case"] for r in rows):
        for pid in ESTIMATORS:
            def m(f):
                return mean(rows, label, lambda r: f(r["errors"][pid]))
            st = {a: (m(lambda e: e["stiffness"][a]["estimate_N_per_rad"]) / 1e3,
                      m(lambda e: e["stiffness"][a]["reference_N_per_rad"]) / 1e3) for a in ("front", "rear")}
            body.append([label, pid, f"{m(lambda e: e['beta_rms_deg']):.3f}", f"{m(lambda e: e['beta_max_error_deg']):.2f}",
                         *(f"{100 * m(lambda e: e[f'fy_{a}']['nrmse']):.1f} / "
                           f"{100 * m(lambda e: e[f'fy_{a}']['relative_rmse']):.1f} %" for a in ("front", "rear")),
                         f"{st['front'][0]:.0f} / {st['front'][1]:.0f}", f"{st['rear'][0]:.0f} / {st['rear'][1]:.0f}"])
    return markdown_table(head, body)


def fx_table(rows: list[dict]) -> str:
    """Fx is open loop and the same equation in every variant: the ``ekf``'s."""
    head = ["case"] + [f"Fx {w} RMSE [N] / NRMSE" for w in WHEEL_SUFFIXES]
    body = []
    for label in dict.fromkeys(r["case"] for r in rows):
        body.append([label] + [f"{mean(rows, label, lambda r: r['errors']['ekf'][f'fx_{w}']['rmse_N']):.0f} / "
                               f"{100 * mean(rows, label, lambda r: r['errors']['ekf'][f'fx_{w}']['nrmse']):.1f} %"
                               for w in WHEEL_SUFFIXES])
    return markdown_table(head, body)


def verdicts(rows: list[dict]) -> dict:
    """The issue's targets and seed 004's claims on the mild run, ``ekf``."""
    e = [r["errors"]["ekf"] for r in rows if r["case"] == "daily driving"][0]
    fy = max(e["fy_front"]["nrmse"], e["fy_rear"]["nrmse"])
    fx = max(e[f"fx_{w}"]["nrmse"] for w in WHEEL_SUFFIXES)
    return {"target Fy NRMSE < 10 %": (fy, fy < TARGETS["fy_nrmse"]),
            "target Fx NRMSE < 10 %": (fx, fx < TARGETS["fx_nrmse"]),
            "target sideslip RMS < 0.3 deg": (e["beta_rms_deg"], e["beta_rms_deg"] < TARGETS["beta_rms_deg"]),
            "seed 004: Fx closely tracked (NRMSE < 10 % on every wheel)": (fx, fx < 0.10),
            "seed 004: per-axle Fy tracked well (NRMSE < 10 %)": (fy, fy < 0.10)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="runs/tyre_force_study")
    ap.add_argument("--seeds", type=int, default=3, help="sensor seeds of the production-sensor cases")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for k, (label, name, overrides, seeded) in enumerate(cases(soft_tyre_file(out))):
        for seed in range(1, (args.seeds if seeded else 1) + 1):
            row = run_case(out, k, label, name, overrides, seed)
            rows.append(row)
            e = row["errors"]["ekf"]
            print(f"{label} seed {seed}: ekf beta {e['beta_rms_deg']:.3f} deg, Fy NRMSE "
                  f"{100 * e['fy_front']['nrmse']:.1f} / {100 * e['fy_rear']['nrmse']:.1f} %", flush=True)
    consumers = consumer_rows(out)
    verdict = verdicts(rows)
    cost = {pid: float(np.mean([r["compute_us_mean"][pid] for r in rows])) for pid in ESTIMATORS}
    conditions = {label: (rows_[0]["speed_kph"], rows_[0]["ay_max"]) for label in dict.fromkeys(r["case"] for r in rows)
                  for rows_ in [[r for r in rows if r["case"] == label]]}
    text = ("# Tyre-force virtual sensing (seed 004) on evoque_ev\n\n"
            f"Means over the sensor seeds (1..{args.seeds}) where the case has production sensors. One tuning "
            "per estimator (scenarios/stacks/tyre_forces_variants.toml). Stiffness: mean over the second half "
            "of the run; reference = the plant tyre's linear cornering stiffness at the current loads.\n\n"
            "| case | speed [km/h] | max abs(ay) [m/s^2] |\n|---|---|---|\n" +
            "".join(f"| {k} | {v[0][0]:.0f}-{v[0][1]:.0f} | {v[1]:.2f} |\n" for k, v in conditions.items()) +
            "\n## Sideslip, per-axle lateral force, cornering stiffness\n\n" + estimator_table(rows) +
            "\n## Longitudinal force per wheel (open loop, the same in every variant)\n\n" + fx_table(rows) +
            "\n## Targets and claims (daily driving, ekf)\n\n| | measured | verdict |\n|---|---|---|\n" +
            "".join(f"| {k} | {v[0]:.3g} | {'holds' if v[1] else 'does not hold'} |\n" for k, v in verdict.items()) +
            "\n## A consumer of the sideslip: the friction estimators (seed000_ev, production sensors)\n\n"
            "Mean over the four wheels of the RMS error of mu from 1 s on; vy from the AUKF's own filter "
            "and from the EKF.\n\n" + consumer_table(consumers) +
            "\nMean compute time per update (this machine): " +
            ", ".join(f"{p} {v:.0f} us" for p, v in cost.items()) + ".\n")
    (out / "summary.md").write_text(text)
    (out / "summary.json").write_text(json.dumps({"cases": rows, "verdicts": verdict, "consumers": consumers, "compute_us_mean": cost},
                                                 indent=2, default=float) + "\n")
    print(f"wrote {out / 'summary.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
