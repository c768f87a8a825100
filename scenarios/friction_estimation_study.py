"""Friction-estimation study: the UKF, Sage-Husa AUKF and IMM-AUKF of
scenarios/stacks/friction_estimation.toml on seed 000's estimator cases, and seed 000's claim.

    python scenarios/friction_estimation_study.py --out runs/friction_study [--seeds 3]

Cases (production sensors, no GNSS; one tuning, the stack file's, for all; each repeated over
the sensor seeds 1..K): split-mu DLC at 60 km/h, the mu step 0.8 -> 0.3 under alternating
drive and regenerative torque (``friction_estimation_mu_step``), the same step at constant
speed (no excitation: the estimates must hold), accelerate-then-brake on mu 0.8 and 0.3, DLC
72 km/h on mu 0.8 and 0.5. Robustness (``--robustness``): the mu-step case with the ECU's
tyre 10 % stiffer than the truth (LKX, LKY = 1.1 in a copy of its .tir), the ECU's mass 10 %
high and the production preset's IMU biases doubled.

Per estimator, case and wheel: convergence time (from the start or the wheel's last friction
change, the time after which |error| stays within 0.05; never: the rest of the run in the
means), RMS error, max error after convergence (over the wheels that converged), overshoot
(how far the estimate passes the new value after a change), oscillation (std of the error
over the last 30 % of the run), mean |error| over the last 30 %. The claim (seed 000 section 3:
"the IMM-AUKF converges faster and oscillates less than the conventional UKF in every case")
is tested per case on the seed means: faster = smaller mean convergence time over the wheels
(inf counts as the run's duration), less oscillation = smaller mean oscillation.

Writes a run directory per case and seed, ``summary.md`` and ``summary.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import vehsim
from vehsim.output import markdown_table
from vehsim.paths import MODELS_DIR, SCENARIOS_DIR
from vehsim.tyre.tir_write import write_tir

STACK = "friction_estimation"
ESTIMATORS = ("ukf", "aukf", "imm")
WHEELS = ("fl", "fr", "rl", "rr")
BAND = 0.05          # convergence band [-]
LAST = 0.3           # share of the run at its end for the oscillation measure

# (label, scenario)
CASES = (
    ("split-mu DLC 60 km/h", "split_mu_dlc_60"),
    ("mu step 0.8 -> 0.3, torque", "friction_estimation_mu_step"),
    ("mu step 0.8 -> 0.3, constant speed", "mu_step_high_low"),
    ("accelerate-brake, mu 0.8", "accel_brake_high_mu"),
    ("accelerate-brake, mu 0.3", "accel_brake_low_mu"),
    ("DLC 72 km/h, mu 0.8", "dlc_72_mu0p8"),
    ("DLC 72 km/h, mu 0.5", "dlc_72_mu0p5"),
)


def scenario(name: str, overrides: dict):
    """The bundled scenario ``name`` with the friction stack (its passthrough controller gives
    way to the stack)."""
    return vehsim.load_scenario(SCENARIOS_DIR / f"{name}.toml", stack=STACK, **overrides)


def wheel_metrics(t: np.ndarray, est: np.ndarray, truth: np.ndarray) -> dict:
    """The metrics of one wheel's estimate (module docstring)."""
    err = est - truth
    changes = np.flatnonzero(np.abs(np.diff(truth)) > 0.01)
    start = changes[-1] + 1 if changes.size else 0
    outside = np.flatnonzero(np.abs(err[start:]) > BAND)
    if outside.size == 0:
        conv_index = start
    elif outside[-1] == len(err) - start - 1:
        conv_index = None
    else:
        conv_index = start + outside[-1] + 1
    conv = float("inf") if conv_index is None else float(t[conv_index] - t[start])
    after = err[conv_index:] if conv_index is not None else np.array([np.nan])
    overshoot = 0.0
    if changes.size:
        step = truth[start] - truth[start - 1]
        overshoot = float(max(0.0, np.max(np.sign(step) * (est[start:] - truth[start:]))))
    tail = err[int((1 - LAST) * len(err)):]
    return {"convergence_s": conv, "rms": float(np.sqrt(np.mean(err ** 2))),
            "max_after_convergence": float(np.max(np.abs(after))), "overshoot": overshoot,
            "oscillation": float(np.std(tail)), "last_mean_abs": float(np.mean(np.abs(tail)))}


def estimator_metrics(res, pid: str) -> dict:
    """Metrics per wheel and their means over the wheels (inf convergence counts as the run's duration)."""
    t = res["t"]
    per = {w: wheel_metrics(t, res[f"est.{pid}.mu_{w}"], res[f"mu_road_{w}"]) for w in WHEELS}
    mean = {k: float(np.mean([min(p[k], t[-1]) if k == "convergence_s" else p[k] for p in per.values()]))
            for k in per["fl"] if k != "max_after_convergence"}
    after = [p["max_after_convergence"] for p in per.values() if np.isfinite(p["convergence_s"])]
    mean["max_after_convergence"] = float(np.mean(after)) if after else float("nan")
    mean["converged_wheels"] = sum(np.isfinite(p["convergence_s"]) for p in per.values())
    return {"wheels": per, "mean": mean}


def run_all(out: Path, cases, seeds: int, overrides: dict | None = None, tag: str = "") -> list[dict]:
    rows = []
    for k, (label, name) in enumerate(cases):
        for seed in range(1, seeds + 1):
            res = vehsim.run(scenario(name, {"seed": seed, **(overrides or {})}), out / f"{tag}{k}_{name}_s{seed}")
            row = {"case": label, "scenario": name, "seed": seed, "status": res.status,
                   **{pid: estimator_metrics(res, pid) for pid in ESTIMATORS},
                   "compute_us_mean": {pid: res.ecu_timing[pid]["compute_us_mean"] for pid in ESTIMATORS}}
            rows.append(row)
            print(f"{tag}{label} seed {seed}: " + ", ".join(
                f"{p} conv {row[p]['mean']['convergence_s']:.2f} s rms {row[p]['mean']['rms']:.3f}"
                for p in ESTIMATORS), flush=True)
    return rows


def seed_mean(rows: list[dict], label: str, pid: str, key: str) -> float:
    """Mean over the seeds (NaN entries, e.g. no wheel converged, left out)."""
    v = np.array([r[pid]["mean"][key] for r in rows if r["case"] == label], float)
    return float(np.mean(v[np.isfinite(v)])) if np.any(np.isfinite(v)) else float("nan")


def claims(rows: list[dict]) -> dict:
    """Seed 000 section 3 per case, on the seed means."""
    out = {}
    for label, _ in CASES:
        if not any(r["case"] == label for r in rows):
            continue
        c = {k: {p: seed_mean(rows, label, p, k) for p in ("ukf", "imm")} for k in ("convergence_s", "oscillation")}
        out[label] = {"faster": c["convergence_s"]["imm"] < c["convergence_s"]["ukf"],
                      "oscillates_less": c["oscillation"]["imm"] < c["oscillation"]["ukf"], **c}
    return out


def table(rows: list[dict]) -> str:
    head = ["case", "estimator", "convergence [s]", "wheels converged", "RMS", "max after conv. (converged wheels)",
            "overshoot", "oscillation", "mean |e| last 30 %"]
    body = []
    for label in dict.fromkeys(r["case"] for r in rows):
        for p in ESTIMATORS:
            m = {k: seed_mean(rows, label, p, k) for k in ("convergence_s", "converged_wheels", "rms",
                                                           "max_after_convergence", "overshoot", "oscillation",
                                                           "last_mean_abs")}
            body.append([label, p, f"{m['convergence_s']:.2f}", f"{m['converged_wheels']:.1f} / 4", f"{m['rms']:.3f}",
                         f"{m['max_after_convergence']:.3f}", f"{m['overshoot']:.3f}", f"{m['oscillation']:.3f}",
                         f"{m['last_mean_abs']:.3f}"])
    return markdown_table(head, body)


def robustness(out: Path, seeds: int) -> list[dict]:
    """The mu-step case with the ECU's tyre 10 % stiffer, its mass +10 % and the IMU biases doubled."""
    stiff = write_tir(MODELS_DIR / "tyres" / "ev_225_55R17.tir", {"LKX": 1.1, "LKY": 1.1},
                      out / "ecu_tyre_stiffer_10pct.tir")
    variants = (("nominal", {}), ("ECU tyre stiffness +10 %", {"ecu.tyre": str(stiff)}),
                ("ECU mass +10 %", {"ecu.mass_scale": 1.1}),
                ("IMU biases doubled", {"sensors.accel.bias": 0.04, "sensors.gyro.bias": 0.002}))
    rows = []
    for label, ov in variants:
        for r in run_all(out, [(label, "friction_estimation_mu_step")], seeds, ov, tag="robust_"):
            rows.append(r)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="runs/friction_study")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--robustness", action="store_true", help="also the miscalibration cases")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = run_all(out, CASES, args.seeds)
    claim = claims(rows)
    text = ("# Friction estimation: UKF, Sage-Husa AUKF and IMM-AUKF against the road's mu\n\n"
            f"Means over {args.seeds} sensor seeds and the four wheels. One tuning for all cases: "
            "scenarios/stacks/friction_estimation.toml.\n\n" + table(rows) +
            "\n## Seed 000 section 3: the IMM-AUKF converges faster and oscillates less than the UKF\n\n"
            "| case | convergence UKF / IMM [s] | faster | oscillation UKF / IMM | less oscillation |\n"
            "|---|---|---|---|---|\n" + "".join(
                f"| {k} | {c['convergence_s']['ukf']:.2f} / {c['convergence_s']['imm']:.2f} | "
                f"{'holds' if c['faster'] else 'does not hold'} | {c['oscillation']['ukf']:.3f} / "
                f"{c['oscillation']['imm']:.3f} | {'holds' if c['oscillates_less'] else 'does not hold'} |\n"
                for k, c in claim.items()))
    cost = {p: float(np.mean([r["compute_us_mean"][p] for r in rows])) for p in ESTIMATORS}
    text += "\nMean compute time per update (this machine): " + ", ".join(f"{p} {v:.0f} us" for p, v in cost.items()) + ".\n"
    summary = {"cases": rows, "claims": claim, "compute_us_mean": cost}
    if args.robustness:
        rob = robustness(out, args.seeds)
        summary["robustness"] = rob
        text += "\n## Robustness of the IMM-AUKF (mu-step case)\n\n" + table(rob)
    (out / "summary.md").write_text(text)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
    print(f"wrote {out / 'summary.md'}")
    return 0 if all(r["status"] == "ok" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
