"""Speed-estimation study: every speed estimator of scenarios/stacks/speed_estimation.toml on
seven cases, against the naive mean of the wheel speeds, and seed 002's radius claim.

    python scenarios/speed_estimation_study.py --out runs/speed_study

Cases (production sensors; one tuning, the stack file's, for all):

* the issue's two: 0.8 g braking from 100 km/h on dry asphalt, a launch on snow holding 20 %
  mean wheel slip (``speed_estimation_braking``, ``speed_estimation_launch``);
* three bundled scenarios with the stack added: seed 001's split-mu regenerative braking,
  seed 002's high-to-low mu launch under torque (Nissan Leaf, front drive), seed 000's double
  lane change at 72 km/h on mu 0.8;
* the ECU miscalibrated (15 % heavier, another tyre: ``speed_estimation_mismatch``), as is;
* the braking case and the miscalibrated one with GNSS given to the Kalman estimator, its
  radius estimated and held fixed: seed 002 section 2.5.1 quotes +-0.25 m/s with a fixed
  radius and +-0.05 m/s with the radius estimated (Gustafsson et al. 2001).

Writes a run directory per case (timeseries.parquet, metrics.json, run.rrd: est.* against
the truth in the Estimates tab), ``summary.md`` and ``summary.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import vehsim
from vehsim.config import load_toml
from vehsim.output import markdown_table
from vehsim.paths import SCENARIOS_DIR

STACK = "speed_estimation"
ESTIMATORS = ("naive", "fuzzy", "kalman")
def _kalman_index() -> int:
    """Where the Kalman estimator stands in the stack file (its overrides address it by index)."""
    tables = load_toml(SCENARIOS_DIR / "stacks" / f"{STACK}.toml")["estimators"]
    return next(i for i, t in enumerate(tables) if t.get("id") == "kalman")


KALMAN = f"estimators[{_kalman_index()}].options"
GNSS = {"sensors.gnss.enabled": True, f"{KALMAN}.use_gnss": True}

# (label, scenario, overrides, with the stack added to a scenario that has none)
CASES = (
    ("braking 0.8 g, dry", "speed_estimation_braking", {}, False),
    ("launch, snow, 20 % slip", "speed_estimation_launch", {}, False),
    ("split-mu braking (seed 001)", "split_mu_braking", {}, True),
    ("high-to-low mu launch (seed 002)", "high_low_mu_under_torque", {}, True),
    ("DLC 72 km/h, mu 0.8 (seeds 000/003)", "dlc_72_mu0p8", {}, True),
    ("braking + GNSS, radius estimated", "speed_estimation_braking", GNSS, False),
    ("braking + GNSS, radius fixed", "speed_estimation_braking",
     GNSS | {f"{KALMAN}.estimate_radius": False}, False),
    ("ECU 15 % heavier, other tyre", "speed_estimation_mismatch", {}, False),
    ("... + GNSS, radius estimated", "speed_estimation_mismatch", GNSS, False),
    ("... + GNSS, radius fixed", "speed_estimation_mismatch",
     GNSS | {f"{KALMAN}.estimate_radius": False}, False),
)


def scenario(name: str, overrides: dict, add_stack: bool):
    """The bundled scenario ``name`` with ``overrides``; ``add_stack`` replaces its single
    controller table (the passthrough) by the speed-estimation stack."""
    path = SCENARIOS_DIR / f"{name}.toml"
    data = load_toml(path)
    if add_stack:
        data.pop("controller", None)
        data.pop("estimator", None)
        data["stack"] = STACK
    return vehsim.scenario_from_dict(data, path, **overrides)


def errors(res, pid: str, where: np.ndarray | None = None) -> tuple[float, float]:
    """RMS and largest |estimate - truth| [m/s] of ``est.<pid>.vx`` (over ``where``)."""
    e = res[f"est.{pid}.vx"] - res["vx"]
    keep = np.isfinite(e) if where is None else np.isfinite(e) & where
    e = e[keep]
    if e.size == 0:
        return float("nan"), float("nan")
    return float(np.sqrt(np.mean(e * e))), float(np.max(np.abs(e)))


def event(res) -> np.ndarray:
    """Where the wheels do not roll freely (the truth: some |kappa| above 0.01 or |ax| above
    1 m/s^2, the car moving): the samples where a speed estimate is hard."""
    kappa = np.max(np.abs([res[f"kappa_{w}"] for w in ("fl", "fr", "rl", "rr")]), axis=0)
    return ((kappa > 0.01) | (np.abs(res["ax"]) > 1.0)) & (res["vx"] > 1.0)


def run_cases(out: Path) -> list[dict]:
    rows = []
    for k, (label, name, overrides, add_stack) in enumerate(CASES):
        res = vehsim.run(scenario(name, overrides, add_stack), out / f"{k}_{name}")
        row = {"case": label, "scenario": name, "status": res.status}
        hard = event(res)
        for pid in ESTIMATORS:
            row[pid] = dict(zip(("rms", "max"), errors(res, pid)))
            row[pid]["event_rms"] = errors(res, pid, hard)[0]
            row[pid]["after_1s"] = dict(zip(("rms", "max"), errors(res, pid, res["t"] >= 1.0)))
            free = (res["t"] >= 1.0) & ~hard & (res["vx"] > 1.0)
            row[pid]["free_after_1s"] = dict(zip(("rms", "max"), errors(res, pid, free)))
        row["event_share"] = float(np.mean(hard))
        row["kalman_radius_scale_end"] = float(res["est.kalman.radius_scale"][-1])
        row["max_abs_kappa"] = float(max(np.max(np.abs(res[f"kappa_{w}"][res["vx"] > 1.0]), initial=0.0)
                                         for w in ("fl", "fr", "rl", "rr")))
        row["compute_us_mean"] = {pid: res.ecu_timing[pid]["compute_us_mean"] for pid in ESTIMATORS}
        rows.append(row)
        print(f"{label}: " + ", ".join(f"{p} {row[p]['rms']:.3f}/{row[p]['max']:.3f}" for p in ESTIMATORS),
              flush=True)
    return rows


def radius_claim(rows: list[dict]) -> dict:
    """Seed 002 2.5.1: estimating the radius shrinks the speed error band from +-0.25 to
    +-0.05 m/s. Measured with GNSS on the nominal calibration (radius 0.3 % off) and on the
    miscalibrated one (6.4 % off): the Kalman estimator with the radius estimated and fixed,
    from t = 1 s (its first second is convergence: five GNSS fixes to decide that the
    calibration's radius is wrong), over the whole run (the 0.8 g stop included) and over
    free rolling only (Gustafsson et al. measured normal driving). Holds (per pair and
    window) if the estimated-radius error is within 0.05 m/s RMS and the fixed-radius one at
    least 3 times larger."""
    out = {}
    for key, prefix in (("nominal", "braking + GNSS"), ("miscalibrated", "... + GNSS")):
        est = next(r for r in rows if r["case"] == f"{prefix}, radius estimated")["kalman"]
        fixed = next(r for r in rows if r["case"] == f"{prefix}, radius fixed")["kalman"]
        for window in ("after_1s", "free_after_1s"):
            e, f = est[window], fixed[window]
            out[f"{key}, {'whole run' if window == 'after_1s' else 'free rolling'}"] = {
                "estimated": e, "fixed": f, "holds": e["rms"] <= 0.05 and f["rms"] >= 3.0 * e["rms"]}
    return out


def summary(rows: list[dict], claim: dict) -> str:
    head = (["case"] + [f"{p} RMS / max (RMS in the event) [m/s]" for p in ESTIMATORS]
            + ["event share", "max |kappa|", "Kalman radius scale"])
    body = [[r["case"]] + [f"{r[p]['rms']:.3f} / {r[p]['max']:.3f} ({r[p]['event_rms']:.3f})" for p in ESTIMATORS]
            + [f"{r['event_share']:.2f}", f"{r['max_abs_kappa']:.2f}", f"{r['kalman_radius_scale_end']:.4f}"]
            for r in rows]
    cost = " ".join(f"{p} {np.mean([r['compute_us_mean'][p] for r in rows]):.0f} us" for p in ESTIMATORS)
    lines = "".join(
        f"| {key} | {c['estimated']['rms']:.3f} / {c['estimated']['max']:.3f} | "
        f"{c['fixed']['rms']:.3f} / {c['fixed']['max']:.3f} | {'holds' if c['holds'] else 'does not hold'} |\n"
        for key, c in claim.items())
    return ("# Speed estimation: every estimator against the true vx\n\n"
            "Errors over the whole run (from the first estimate) and, in brackets, over the event: "
            "where the wheels do not roll freely (some true |kappa| > 0.01 or |ax| > 1 m/s^2, "
            "vx > 1 m/s; 'event share' is its fraction of the run). The naive estimate is the mean "
            "of the wheel speeds x the calibrated radii. One tuning for all cases: "
            "scenarios/stacks/speed_estimation.toml.\n\n" + markdown_table(head, body)
            + f"\nMean compute time per update (this machine): {cost}.\n\n"
            "## Seed 002 section 2.5.1: radius estimation (Gustafsson et al. 2001)\n\n"
            "Claim: +-0.25 m/s with a fixed radius, +-0.05 m/s with the radius estimated. Measured "
            "with the Kalman estimator and GNSS in the 0.8 g stop case, RMS / max [m/s] from t = 1 s, "
            "over the whole run and over free rolling only (the claim's normal driving); holds where "
            "the estimated radius stays within 0.05 m/s RMS and the fixed one is at least 3 x larger.\n\n"
            "| ECU calibration, window | radius estimated | radius fixed | claim |\n|---|---|---|---|\n" + lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="runs/speed_study")
    out = Path(ap.parse_args(argv).out)
    out.mkdir(parents=True, exist_ok=True)
    rows = run_cases(out)
    claim = radius_claim(rows)
    (out / "summary.md").write_text(summary(rows, claim))
    (out / "summary.json").write_text(json.dumps({"cases": rows, "radius_claim": claim}, indent=2) + "\n")
    print(f"wrote {out / 'summary.md'}")
    return 0 if all(r["status"] == "ok" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
