"""Yaw-stability control study: seed 000's comparison and seed 001's cases on the 14-DOF plant.

    python scenarios/yaw_stability_study.py --out runs/yaw_stability_study [--fmvss]

Seed 000 (section 4.5): three configurations on four cases, all on seed000_ev,

* uncontrolled (``<case>.toml``), the baseline SMC AFS + torque vectoring
  (``<case>_smc.toml``, stack ``yaw_smc``) and the proposed three-step controller with 4WS and
  minimum-workload QP allocation (``<case>_three_step.toml``, stack ``yaw_three_step``);
* the controlled ones twice: with the oracle friction the case gives as ECU calibration
  (``[ecu] road_mu``) and with the IMM-AUKF estimate (stacks ``yaw_*_estimated_mu``, the
  oracle removed);
* cases: DLC 72 km/h on mu 0.8 and 0.5, step steer 108 km/h on mu 0.5, DLC 108 km/h on mu 0.5
  (ISO 3888-1 course, path follower; the step steer open loop).

Metrics: peak yaw rate, yaw-rate error RMS against the plant's friction-bounded reference
(eqs 29-31, road mu), peak sideslip, time outside the eq 32 region (the ECU model's table,
``controllers.yaw.stability_region``, looked up at the true speed, steer and road mu), path
deviation and cone hits, the chattering index of the four torque commands (mean), the step's
yaw-rate overshoot over its value 1.5-2.0 s after the step, and each plug-in's cost per update.

Seed 001: the 3 m lane change at 60 km/h on packed snow with dry-road steering and the split-mu
regenerative stop at 60 km/h, each without and with the fuzzy DYC + slip controller
(``*_fuzzy.toml``), the stop also with the DYC alone (``split_mu_braking_fuzzy_no_slip``).
Seed 001's reference (eq 12) has no friction term, so these have no oracle / estimate pair.

The seeds' claims are judged in ``study.md`` (holds / does not hold, with the numbers);
``vehsim compare`` of each case's configurations (table, PNGs, study.rrd with the phase planes
side by side) in ``<case>/compare``; ``--fmvss`` adds the FMVSS 126 series per controller.
One tuning per controller, in its stack file; nothing here changes a gain.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

import vehsim
from controllers.yaw.stability_region import cached_table
from vehsim.output import markdown_table
from vehsim.paths import SCENARIOS_DIR
from vehsim.study import compare

SEED000 = (("DLC 72 km/h, mu 0.8", "dlc_72_mu0p8"), ("DLC 72 km/h, mu 0.5", "dlc_72_mu0p5"),
           ("step steer 108 km/h, mu 0.5", "step_steer_108_mu0p5"), ("DLC 108 km/h, mu 0.5", "dlc_108_mu0p5"))
# label, scenario suffix, stack with the estimated friction (None: uncontrolled)
CONFIGS = (("uncontrolled", "", None), ("SMC AFS+TV", "_smc", "yaw_smc_estimated_mu"),
           ("three-step 4WS+QP", "_three_step", "yaw_three_step_estimated_mu"))
STEP_TIME = 1.0                 # s, the step steer's start (scenarios/step_steer_108_mu0p5.toml)
STEP_SETTLED = (2.5, 3.0)       # s, the window of the step's "steady" yaw rate (the car coasts)
OUTSIDE_TOLERANCE = 0.01        # s: "stays in the region" allows one 10 ms sample
NO_OVERSHOOT = 0.05             # "no overshoot": below 5 % of the settled yaw rate
WHEELS = ("fl", "fr", "rl", "rr")


def run(out: Path, name: str, overrides: dict, band) -> tuple[Path, object]:
    """One run into ``out/<name>[_estimated]``; returns (directory, result)."""
    scenario = vehsim.load_scenario(SCENARIOS_DIR / f"{name}.toml", **overrides)
    where = out / (name + ("_estimated_mu" if "stack" in overrides else ""))
    return where, vehsim.run(scenario, where, stability_band=band)


def seed000_row(case: str, config: str, mu_mode: str, res) -> dict:
    m = res.metrics["metrics"]
    value = lambda k: float(m[k]["value"]) if k in m else math.nan
    row = {"case": case, "config": config, "mu": mu_mode, "status": res.status,
           "peak_yaw_rate_deg_s": math.degrees(value("max_abs_yaw_rate")),
           "yaw_rate_error_rms_deg_s": math.degrees(value("yaw_rate_error_rms")),
           "peak_sideslip_deg": math.degrees(value("peak_sideslip")),
           "time_outside_region_s": value("phase_plane_time_outside"),
           "path_deviation_max_m": value("path_deviation_max"), "cone_hits": value("cone_hits"),
           "chattering_Nm_s": float(np.mean([value(f"chattering_cmd_torque_{w}") for w in WHEELS])),
           "compute_us": compute_us(m),
           "real_time_factor": float(res.metrics["real_time_factor"]["value"])}
    if case.startswith("step"):
        row["overshoot"] = step_overshoot(res["t"], res["yaw_rate"])
    return row


def compute_us(m: dict) -> dict[str, float]:
    """Each plug-in's mean compute time per update [us] from a run's metrics (by plug-in id)."""
    return {k[4:-16]: float(v["value"]) for k, v in m.items() if k.endswith("_compute_us_mean")}


def step_overshoot(t: np.ndarray, r: np.ndarray) -> float:
    """(peak |r| after the step - settled |r|) / settled |r| [-]; settled: the mean over
    ``STEP_SETTLED`` (the car coasts, so later values fall with the speed)."""
    settled = float(np.mean(np.abs(r[(t >= STEP_SETTLED[0]) & (t <= STEP_SETTLED[1])])))
    return (float(np.max(np.abs(r[t >= STEP_TIME]))) - settled) / settled


def run_seed000(out: Path) -> list[dict]:
    rows = []
    for case, name in SEED000:
        band = None
        dirs = []
        for config, suffix, estimated in CONFIGS:
            modes = [("oracle", {})] + ([("estimated", {"stack": estimated, "ecu.road_mu": None})] if estimated else [])
            for mu_mode, overrides in modes:
                if band is None:
                    band = cached_table(vehsim.load_scenario(SCENARIOS_DIR / f"{name}.toml").calibration)
                where, res = run(out / name, name + suffix, overrides, band)
                dirs.append(where)
                row = seed000_row(case, config, mu_mode if estimated else "-", res)
                rows.append(row)
                print(f"{case} | {config} | {row['mu']}: peak r {row['peak_yaw_rate_deg_s']:.1f} deg/s, "
                      f"beta {row['peak_sideslip_deg']:.2f} deg, cones {row['cone_hits']:.0f}", flush=True)
        compare(dirs, out / name / "compare")
    return rows


def seed000_table(rows: list[dict]) -> str:
    head = ["case", "configuration", "mu", "peak r [deg/s]", "r error RMS [deg/s]", "peak beta [deg]",
            "outside region [s]", "path dev. max [m]", "cones", "chattering [N m/s]", "overshoot", "status"]
    body = [[r["case"], r["config"], r["mu"], f"{r['peak_yaw_rate_deg_s']:.2f}", f"{r['yaw_rate_error_rms_deg_s']:.2f}",
             f"{r['peak_sideslip_deg']:.2f}", f"{r['time_outside_region_s']:.2f}", f"{r['path_deviation_max_m']:.2f}",
             f"{r['cone_hits']:.0f}", f"{r['chattering_Nm_s']:.0f}",
             f"{100 * r['overshoot']:.1f} %" if "overshoot" in r else "", r["status"]] for r in rows]
    return markdown_table(head, body)


def pick(rows, case, config, mu="oracle"):
    for r in rows:
        if r["case"] == case and r["config"] == config and r["mu"] in (mu, "-"):
            return r
    raise KeyError((case, config, mu))


def seed000_claims(rows: list[dict]) -> list[tuple[str, str, str, bool]]:
    """(claim, friction, the numbers, holds) per claim of seed 000 section 4.5 and friction mode."""
    unc, smc, ts = (c[0] for c in CONFIGS)
    out = []
    for mu in ("oracle", "estimated"):
        case = SEED000[0][0]
        u, s, p = (pick(rows, case, c, mu)["peak_yaw_rate_deg_s"] for c in (unc, smc, ts))
        out.append(("DLC 72 km/h mu 0.8: three-step has the smallest yaw-rate peak", mu,
                    f"peak r {p:.2f} vs SMC {s:.2f}, uncontrolled {u:.2f} deg/s", p < min(s, u)))
        case = SEED000[1][0]
        u, s, p = (pick(rows, case, c, mu)["peak_sideslip_deg"] for c in (unc, smc, ts))
        out.append(("DLC 72 km/h mu 0.5: three-step suppresses the sideslip", mu,
                    f"peak beta {p:.2f} vs SMC {s:.2f}, uncontrolled {u:.2f} deg", p < min(s, u)))
        cs, cp = (pick(rows, case, c, mu)["chattering_Nm_s"] for c in (smc, ts))
        out.append(("DLC 72 km/h mu 0.5: the SMC shows noticeable chattering (more than three-step)", mu,
                    f"torque chattering SMC {cs:.0f} vs three-step {cp:.0f} N m/s", cs > cp))
        case = SEED000[2][0]
        u, s, p = (pick(rows, case, c, mu)["overshoot"] for c in (unc, smc, ts))
        out.append((f"step 108 km/h mu 0.5: three-step without overshoot (< {100 * NO_OVERSHOOT:.0f} %)", mu,
                    f"overshoot {100 * p:.1f} % vs SMC {100 * s:.1f} %, uncontrolled {100 * u:.1f} %",
                    p < NO_OVERSHOOT))
        case = SEED000[3][0]
        u, s, p = (pick(rows, case, c, mu)["time_outside_region_s"] for c in (unc, smc, ts))
        out.append(("DLC 108 km/h mu 0.5: three-step stays in the stable region", mu,
                    f"time outside {p:.2f} s vs SMC {s:.2f}, uncontrolled {u:.2f} s", p <= OUTSIDE_TOLERANCE))
    return out


# ---- seed 001 ------------------------------------------------------------------------------

SEED001_LANE = (("no controller", "lane_change"), ("fuzzy DYC + slip control", "lane_change_fuzzy"))
SEED001_SPLIT = (("no controller", "split_mu_braking"), ("fuzzy DYC + slip control", "split_mu_braking_fuzzy"),
                 ("fuzzy DYC, no slip control", "split_mu_braking_fuzzy_no_slip"))
LANE_TARGET = 3.0     # m
LOCK_SLIP = -0.5      # a wheel whose slip passes this is counted as locking


def lane_change_row(config: str, res) -> dict:
    x, y = res["x"], res["y"]
    offset = y - y[0]
    reached = np.flatnonzero(offset >= LANE_TARGET)
    m = res.metrics["metrics"]
    return {"config": config, "status": res.status,
            "final_offset_m": float(m["lane_change_lateral_offset"]["value"]),
            "max_offset_m": float(np.max(offset)),
            "distance_to_3m": float(x[reached[0]] - x[0]) if reached.size else math.nan,
            "yaw_rate_error_rms_deg_s": math.degrees(float(m["yaw_rate_error_rms"]["value"]))
            if "yaw_rate_error_rms" in m else math.nan,
            "compute_us": compute_us(m)}


def split_mu_row(config: str, res) -> dict:
    m = res.metrics["metrics"]
    t = res["t"]
    lock = {w: first_time(t, res[f"kappa_{w}"] < LOCK_SLIP) for w in ("fl", "rl")}
    return {"config": config, "status": res.status,
            "lateral_deviation_m": float(m["lateral_deviation"]["value"]),
            "heading_change_deg": math.degrees(float(m["heading_change"]["value"])),
            "stopping_distance_m": float(m["stopping_distance"]["value"]),
            "lock_time_fl_s": lock["fl"], "lock_time_rl_s": lock["rl"],
            "compute_us": compute_us(m)}


def first_time(t: np.ndarray, flags: np.ndarray) -> float:
    i = np.flatnonzero(flags)
    return float(t[i[0]]) if i.size else math.nan


def run_seed001(out: Path) -> tuple[list[dict], list[dict]]:
    lane, split = [], []
    for rows, cases, make in ((lane, SEED001_LANE, lane_change_row), (split, SEED001_SPLIT, split_mu_row)):
        dirs = []
        for config, name in cases:
            where, res = run(out / cases[0][1], name, {}, None)
            dirs.append(where)
            rows.append(make(config, res))
            print(f"{name}: {rows[-1]}", flush=True)
        compare(dirs, out / cases[0][1] / "compare")
    return lane, split


def seed001_claims(lane: list[dict], split: list[dict]) -> list[tuple[str, str, str, bool]]:
    unc, fz = lane
    s_unc, s_fz, s_dyc = split
    fmt = lambda r: f"{r['lateral_deviation_m']:+.2f} m, {r['heading_change_deg']:+.1f} deg"
    locks = lambda r: f"fl {r['lock_time_fl_s']:.2f} s, rl {r['lock_time_rl_s']:.2f} s"
    # the seed: "the left side tires are saturated and blocked even earlier than in case of no
    # controller": every left wheel that locks without control locks earlier with the DYC alone
    locking = [w for w in ("fl", "rl") if not math.isnan(s_unc[f"lock_time_{w}_s"])]
    earlier = bool(locking) and all(s_dyc[f"lock_time_{w}_s"] < s_unc[f"lock_time_{w}_s"] for w in locking)
    return [("lane change on snow: with control the 3 m offset is reached", "-",
             f"with control max {fz['max_offset_m']:.2f} m (3 m after {fz['distance_to_3m']:.0f} m), "
             f"without {unc['max_offset_m']:.2f} m", fz["max_offset_m"] >= LANE_TARGET > unc["max_offset_m"]),
            ("split-mu stop: with control lateral deviation and heading change near zero (< 0.5 m, < 2 deg)", "-",
             f"with control {fmt(s_fz)}; without {fmt(s_unc)}",
             abs(s_fz["lateral_deviation_m"]) < 0.5 and abs(s_fz["heading_change_deg"]) < 2.0),
            ("split-mu stop: with DYC but no slip control the left wheels lock earlier than without control", "-",
             f"DYC only: {locks(s_dyc)}; no control: {locks(s_unc)}", earlier)]


def seed001_tables(lane: list[dict], split: list[dict]) -> str:
    t1 = markdown_table(["configuration", "final offset [m]", "max offset [m]", "distance to 3 m [m]",
                         "r error RMS [deg/s]", "status"],
                        [[r["config"], f"{r['final_offset_m']:.2f}", f"{r['max_offset_m']:.2f}",
                          f"{r['distance_to_3m']:.0f}", f"{r['yaw_rate_error_rms_deg_s']:.2f}", r["status"]] for r in lane])
    t2 = markdown_table(["configuration", "lateral deviation [m]", "heading change [deg]", "stopping distance [m]",
                         f"fl slip < {LOCK_SLIP} at [s]", f"rl slip < {LOCK_SLIP} at [s]", "status"],
                        [[r["config"], f"{r['lateral_deviation_m']:+.2f}", f"{r['heading_change_deg']:+.1f}",
                          f"{r['stopping_distance_m']:.1f}", f"{r['lock_time_fl_s']:.2f}", f"{r['lock_time_rl_s']:.2f}",
                          r["status"]] for r in split])
    return "### 3 m lane change, 60 km/h, packed snow\n\n" + t1 + "\n### Split-mu regenerative stop, 60 km/h\n\n" + t2


# ---- FMVSS 126 -----------------------------------------------------------------------------

FMVSS_CONFIGS = (("uncontrolled", {}), ("SMC AFS+TV", {"stack": "yaw_smc", "ecu.road_mu": 1.0}),
                 ("three-step 4WS+QP", {"stack": "yaw_three_step", "ecu.road_mu": 1.0}),
                 ("fuzzy DYC + slip", {"stack": "fuzzy_dyc"}),
                 # not the seed's: its eq 12 reference has no friction bound (a variant, one option)
                 ("fuzzy DYC + slip, friction-bounded reference", {"stack": "fuzzy_dyc", "ecu.road_mu": 1.0,
                                                                   "controllers[0].options.friction_bound": True}))


def run_fmvss(out: Path) -> list[dict]:
    from vehsim.manoeuvres.fmvss126_runner import run_fmvss126
    rows = []
    for label, overrides in FMVSS_CONFIGS:
        where = out / "fmvss126" / label.split(",")[0].split()[0].lower().replace("-", "_")
        res = run_fmvss126(where.with_name(where.name + ("_bounded" if "bounded" in label else "")),
                           overrides=overrides).as_dict()
        runs = [r for r in res["runs"] if r["failure"] is None]
        rows.append({"config": label, "result": res["result"], "a_deg": res["a_deg"]["value"],
                     "max_ratio_1s": max(r["yaw_ratio_1s"] for r in runs),
                     "max_ratio_1_75s": max(r["yaw_ratio_1_75s"] for r in runs),
                     # S7.9.4: the displacement is judged only at 5 A and above
                     "min_displacement_m": min((r["lateral_displacement"] for r in runs
                                                if r["passed_responsiveness"] is not None), default=math.nan),
                     "runs": len(res["runs"])})
        print(f"FMVSS 126 {label}: {rows[-1]}", flush=True)
    return rows


def fmvss_table(rows: list[dict]) -> str:
    return markdown_table(["configuration", "result", "A [deg]", "max yaw ratio 1 s [%] (limit 35)",
                           "max yaw ratio 1.75 s [%] (limit 20)", "min lateral displacement [m] (>= 1.83)", "runs"],
                          [[r["config"], r["result"], f"{r['a_deg']:.1f}", f"{r['max_ratio_1s']:.1f}",
                            f"{r['max_ratio_1_75s']:.1f}", f"{r['min_displacement_m']:.2f}", str(r["runs"])] for r in rows])


def claims_table(claims) -> str:
    return markdown_table(["claim", "friction", "measured", "verdict"],
                          [[c, mu, text, "holds" if ok else "does not hold"] for c, mu, text, ok in claims])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="runs/yaw_stability_study")
    ap.add_argument("--fmvss", action="store_true", help="also the FMVSS 126 series per controller (about 10 min)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = run_seed000(out)
    lane, split = run_seed001(out)
    claims = seed000_claims(rows) + seed001_claims(lane, split)
    fmvss = run_fmvss(out) if args.fmvss else []
    text = ("# Yaw-stability control on the 14-DOF plant (seeds 000 and 001)\n\n"
            "One tuning per controller (its stack file). mu: oracle = the road's friction given as ECU "
            "calibration, estimated = the IMM-AUKF estimate.\n\n## Seed 000: configurations and cases\n\n" +
            seed000_table(rows) + "\n## Seed 001: fuzzy DYC and slip control\n\n" + seed001_tables(lane, split) +
            "\n## Claims\n\n" + claims_table(claims) +
            ("\n## FMVSS 126 sine with dwell, dry asphalt, 80 km/h\n\n" + fmvss_table(fmvss) if fmvss else ""))
    (out / "study.md").write_text(text)
    (out / "study.json").write_text(json.dumps({"seed000": rows, "lane_change": lane, "split_mu": split,
                                                "claims": [{"claim": c, "friction": mu, "measured": t, "holds": ok}
                                                           for c, mu, t, ok in claims], "fmvss126": fmvss},
                                               indent=1, default=float))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
