"""Seed 003's study on the 14-DOF plant: LTV-MPC path following and sliding-mode fault-tolerant
yaw control under motor faults, and the controller in the loop over UDP.

    python scenarios/path_fault_study.py --out runs/path_fault_study [--no-chil]

Cases (seed 003 sections 4 and 5.2), all the ISO 3888-1 double lane change at 72 km/h on
mu 0.3 with seed003_ev: no fault (``dlc_72_mu0p3``); M2 0.5 and M3 0.3 from 3 s
(``dlc_mu0p3_faults_m2m3``); M1 0.6 and M3 0.3 from 5 s (``dlc_mu0p3_faults_m1m3``); M4 lost at
4 s (``dlc_mu0p3_fault_m4``). Configurations: uncontrolled (the path-following test driver,
even torque: ``<case>.toml``), MPC only (``<case>_mpc``), MPC + FOSMC (``<case>_fosmc``), MPC +
SOSMC with DOB (``<case>_sosmc``), each controlled one with fault-tolerant allocation, twice:
on the ECU's estimated fault factors (motor_fault) and on the true ones given as calibration
(``[ecu] oracle_faults``, motor_fault_oracle), which separates estimation from allocation.

Metrics per run: path deviation max / RMS, yaw-rate error RMS against the friction-bounded
reference, peak sideslip, the chattering index of the four torque commands (mean) and of the
SMC's yaw moment, cone hits, the lowest speed after the first fault, the fault estimator's
detection delay, the MPC's solve time per step (mean, p99) and its fallbacks. The seed's
claims are judged in ``study.md`` (holds / does not hold, with the numbers); ``vehsim compare``
of each case's configurations in ``<course>/<case>/compare`` (table, PNGs, study.rrd). Then a curve of
path deviation against added loop latency (0-100 ms, the link model in process) for the M4
case with SOSMC (``latency.png``), and with ``--chil`` (default on) the controller in the
loop: lock-step over UDP against in process (bit-identical columns), real time with the
dropped-command count, the ECU's compute time per tick and its margin to a 10 ms period.
One tuning per controller, in its stack file (``scenarios/stacks/seed003_*.toml``); nothing
here changes a gain.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

import vehsim
from vehsim.metrics import chattering_index
from vehsim.output import markdown_table
from vehsim.bench import held_updates, tick_compute_us
from vehsim.paths import SCENARIOS_DIR
from vehsim.study import compare

CASES = (("case 1: no fault", "dlc_72_mu0p3", math.inf), ("case 2: M2 0.5, M3 0.3 at 3 s", "dlc_mu0p3_faults_m2m3", 3.0),
         ("case 3: M1 0.6, M3 0.3 at 5 s", "dlc_mu0p3_faults_m1m3", 5.0), ("CHIL: M4 lost at 4 s", "dlc_mu0p3_fault_m4", 4.0))
CONFIGS = (("uncontrolled", ""), ("MPC", "_mpc"), ("MPC + FOSMC", "_fosmc"), ("MPC + SOSMC + DOB", "_sosmc"))
# Not the seed's configurations, run on the estimated fault factors, outside the claims but the
# second: "without fault-tolerant control" (seed 003 figs 7, 8, 10, 11) as the MPC over an even
# split of its torque (no fault factors, no tyre utilisation), and the MPC over the fault-tolerant
# allocation without the friction-ellipse bounds (the seed's motor limits only), which shows
# what that bound does to the MPC alone.
EXTRA = (("MPC, even allocation (no FTC)", "_mpc", {"controllers[1].name": "even_allocation",
                                                    "controllers[1].inputs": {}, "controllers[1].options": {}}),
         ("MPC, motor-limit bounds only", "_mpc", {"controllers[1].options.friction_bound": False}))
ORACLE = {"ecu.oracle_faults": True, "estimators[0].name": "motor_fault_oracle"}
# The scenarios' course is ISO 3888-1 (lane offset 3.5 m): at 72 km/h its centre path asks
# about 7.7 m/s^2 of a road that gives 2.9, so no controller can stay on it (every
# configuration hits cones). The seed's course is not given; its 0.27 m path errors say it was
# one the road allows. The study therefore also runs the same layout with the lane offset cut
# to 1.5 m (peak demand about 2.6 m/s^2, 0.9 mu g: at the limit, not past it).
COURSES = (("ISO 3888-1, lane offset 3.5 m", "iso", {}),
           ("ISO 3888-1 layout, lane offset 1.5 m", "offset_1p5", {"track.lane_offset": 1.5}))
LATENCIES_MS = (0.0, 10.0, 20.0, 50.0, 100.0)
STABLE_SIDESLIP = 0.1          # rad: the "stable" bound for the M4 case
WHEELS = ("fl", "fr", "rl", "rr")


def run(where: Path, name: str, overrides: dict, **kw):
    """One run of scenario ``name`` into ``where`` (written: metrics.json, timeseries, run.rrd)."""
    scenario = vehsim.load_scenario(SCENARIOS_DIR / f"{name}.toml", **overrides)
    return vehsim.run(scenario, where, **kw)


def row_of(case: str, config: str, faults: str, fault_time: float, res) -> dict:
    m = res.metrics["metrics"]
    value = lambda k: float(m[k]["value"]) if k in m else math.nan
    t = res["t"]
    after = t >= (fault_time if math.isfinite(fault_time) else 0.0)
    row = {"case": case, "config": config, "faults": faults, "status": res.status,
           "path_deviation_max_m": value("path_deviation_max"), "path_deviation_rms_m": value("path_deviation_rms"),
           "yaw_rate_error_rms_deg_s": math.degrees(value("yaw_rate_error_rms")),
           "peak_sideslip_rad": value("peak_sideslip"), "cone_hits": value("cone_hits"),
           "torque_chattering_Nm_s": float(np.mean([value(f"chattering_cmd_torque_{w}") for w in WHEELS])),
           "mz_chattering_Nm_s": (chattering_index(t, res["ctrl.smc.mz"])["value"] if "ctrl.smc.mz" in res.channels
                                  else math.nan),
           "min_speed_after_fault_kph": float(np.min(res["vx"][after])) * 3.6,
           "real_time_factor": float(res.metrics["real_time_factor"]["value"])}
    if "est.fault.detection_time" in res.channels and math.isfinite(fault_time):
        detected = float(res["est.fault.detection_time"][-1])
        row["detection_delay_ms"] = (detected - fault_time) * 1e3
    if "ecu.mpc.compute_us" in res.channels:
        solve = held_updates(res["ecu.mpc.compute_us"])
        status = res["ctrl.mpc.status"]
        row |= {"mpc_solve_us_mean": float(np.mean(solve)), "mpc_solve_us_p99": float(np.percentile(solve, 99)),
                "mpc_fallbacks": int(np.sum(np.diff(np.r_[0.0, status == 1.0].astype(float)) > 0))}
    row["compute_us"] = {k[4:-16]: float(v["value"]) for k, v in m.items() if k.endswith("_compute_us_mean")}
    return row


def run_cases(out: Path, course: dict) -> list[dict]:
    rows = []
    for case, name, fault_time in CASES:
        runs = [(config, suffix, {}, bool(suffix)) for config, suffix in CONFIGS]
        runs += [(config, suffix, extra, False) for config, suffix, extra in EXTRA]
        for config, suffix, extra, with_oracle in runs:
            modes = [("estimated", {})] + ([("oracle", ORACLE)] if with_oracle else [])
            for faults, overrides in modes:
                label = name + suffix + ("_oracle" if faults == "oracle" else "") + _tag(config)
                res = run(out / name / label, name + suffix, extra | overrides | course)
                rows.append(row_of(case, config, faults if suffix else "-", fault_time, res))
                r = rows[-1]
                print(f"{case} | {config} | {r['faults']}: dev {r['path_deviation_max_m']:.2f} m, beta "
                      f"{r['peak_sideslip_rad']:.3f} rad, cones {r['cone_hits']:.0f}, {r['status']}", flush=True)
        compare_case(out / name)
    return rows


def _tag(config: str) -> str:
    """The run directory's suffix of an EXTRA configuration."""
    return {"MPC, even allocation (no FTC)": "_even", "MPC, motor-limit bounds only": "_motor_bounds"}.get(config, "")


def compare_case(where: Path) -> None:
    """``vehsim compare`` of a case's runs (estimated fault factors): table, PNGs, study.rrd."""
    dirs = sorted(d for d in where.iterdir() if d.is_dir() and d.name != "compare" and not d.name.endswith("_oracle"))
    compare(dirs, where / "compare")


def cases_table(rows: list[dict]) -> str:
    head = ["case", "configuration", "fault factors", "path dev. max / RMS [m]", "r error RMS [deg/s]",
            "peak beta [rad]", "torque chattering [N m/s]", "dMz chattering [N m/s]", "cones",
            "min speed after fault [km/h]", "detection delay [ms]", "MPC solve mean / p99 [us]", "fallbacks", "status"]
    f = lambda v, spec: "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)
    body = [[r["case"], r["config"], r["faults"], f"{r['path_deviation_max_m']:.2f} / {r['path_deviation_rms_m']:.2f}",
             f(r["yaw_rate_error_rms_deg_s"], ".2f"), f(r["peak_sideslip_rad"], ".3f"),
             f(r["torque_chattering_Nm_s"], ".0f"), f(r["mz_chattering_Nm_s"], ".0f"), f(r["cone_hits"], ".0f"),
             f(r["min_speed_after_fault_kph"], ".1f"), f(r.get("detection_delay_ms"), ".0f"),
             (f"{r['mpc_solve_us_mean']:.0f} / {r['mpc_solve_us_p99']:.0f}" if "mpc_solve_us_mean" in r else "-"),
             str(r.get("mpc_fallbacks", "-")), r["status"]] for r in rows]
    return markdown_table(head, body)


def _pick(rows, case_name: str, config: str, faults: str = "estimated") -> dict:
    case = next(c for c, n, _ in CASES if n == case_name)
    return next(r for r in rows if r["case"] == case and r["config"] == config
                and r["faults"] in (faults, "-"))


def claims(rows: list[dict]) -> list[tuple[str, str, bool]]:
    """Seed 003's claims, each judged on the estimated fault factors (the ECU's own view)."""
    mpc, fo, so = (lambda n, c=c: _pick(rows, n, c) for c in ("MPC", "MPC + FOSMC", "MPC + SOSMC + DOB"))
    dev = lambda r: r["path_deviation_max_m"]
    ok_path = lambda r: r["status"] == "ok" and dev(r) < 1.0
    out = []
    c1 = [mpc("dlc_72_mu0p3"), fo("dlc_72_mu0p3"), so("dlc_72_mu0p3")]
    b = lambda r: r["peak_sideslip_rad"]
    stable = lambda r: r["status"] == "ok" and b(r) < STABLE_SIDESLIP
    out.append((f"case 1: MPC alone loses stability, MPC + FOSMC and MPC + SOSMC keep it (peak sideslip < "
                f"{STABLE_SIDESLIP} rad)", f"peak beta MPC {b(c1[0]):.3f}, FOSMC {b(c1[1]):.3f}, SOSMC {b(c1[2]):.3f} rad",
                not stable(c1[0]) and stable(c1[1]) and stable(c1[2])))
    out.append(("case 1: MPC + FOSMC and MPC + SOSMC follow the path (max deviation < 1 m)",
                f"max deviation MPC {dev(c1[0]):.2f}, FOSMC {dev(c1[1]):.2f}, SOSMC {dev(c1[2]):.2f} m",
                ok_path(c1[1]) and ok_path(c1[2])))
    out.append(("case 1: SOSMC's max path error is smaller than FOSMC's (seed: 0.27 vs 0.66 m, -59 %)",
                f"{dev(c1[2]):.2f} vs {dev(c1[1]):.2f} m ({100 * (dev(c1[2]) / dev(c1[1]) - 1):+.0f} %)",
                dev(c1[2]) < dev(c1[1])))
    out.append(("case 1: SOSMC's peak sideslip is smaller than FOSMC's (seed: -17.1 %)",
                f"{b(c1[2]):.4f} vs {b(c1[1]):.4f} rad ({100 * (b(c1[2]) / b(c1[1]) - 1):+.0f} %)", b(c1[2]) < b(c1[1])))
    ch = lambda r: r["mz_chattering_Nm_s"]
    out.append(("case 1: SOSMC + DOB reduces the chattering of the yaw moment against FOSMC (seed: -94.6 %)",
                f"{ch(c1[2]):.0f} vs {ch(c1[1]):.0f} N m/s ({100 * (ch(c1[2]) / ch(c1[1]) - 1):+.0f} %)",
                ch(c1[2]) < ch(c1[1])))
    every = [(n, fo(n), so(n)) for _, n, _ in CASES]
    tq = lambda r: r["torque_chattering_Nm_s"]
    out.append(("every case: SOSMC + DOB reduces the torque commands' chattering against FOSMC",
                "; ".join(f"{n}: {tq(s):.0f} vs {tq(f):.0f}" for n, f, s in every),
                all(tq(s) < tq(f) for _, f, s in every)))
    faults = [n for _, n, t in CASES if math.isfinite(t) and "m4" not in n]
    speed = lambda r: r["min_speed_after_fault_kph"]
    no_ftc = lambda n: _pick(rows, n, "MPC, even allocation (no FTC)")
    out.append(("cases 2, 3: with fault-tolerant control the speed holds after the fault (within 3 km/h of 72), "
                "without it (MPC over an even split) it drops", "; ".join(
                    f"{n}: SOSMC {speed(so(n)):.1f}, MPC + FT allocation {speed(mpc(n)):.1f}, MPC without FTC "
                    f"{speed(no_ftc(n)):.1f} km/h" for n in faults),
                all(speed(so(n)) > 69.0 and speed(no_ftc(n)) < speed(so(n)) - 1.0 for n in faults)))
    out.append(("cases 2, 3: SOSMC under faults tracks better than FOSMC without (max deviation)",
                "; ".join(f"{n}: {dev(so(n)):.2f}" for n in faults) + f" vs {dev(c1[1]):.2f} m",
                all(dev(so(n)) < dev(c1[1]) for n in faults)))
    m4 = [_pick(rows, "dlc_mu0p3_fault_m4", "uncontrolled"), mpc("dlc_mu0p3_fault_m4"), so("dlc_mu0p3_fault_m4")]
    out.append((f"M4 lost: MPC alone loses stability, SOSMC + DOB keeps the car stable (peak sideslip < "
                f"{STABLE_SIDESLIP} rad; the issue's target, uncontrolled 0.96 rad)",
                f"peak beta uncontrolled {b(m4[0]):.3f}, MPC {b(m4[1]):.3f}, SOSMC {b(m4[2]):.3f} rad",
                stable(m4[2]) and not stable(m4[1])))
    out.append(("M4 lost: SOSMC + DOB follows the path (max deviation < 1 m)",
                f"max deviation uncontrolled {dev(m4[0]):.2f}, MPC {dev(m4[1]):.2f}, SOSMC {dev(m4[2]):.2f} m",
                ok_path(m4[2])))
    return out


def latency_sweep(out: Path) -> list[dict]:
    """M4 case with SOSMC on each course, the link model's latency added in process (0-100 ms)."""
    rows = []
    for course, key, overrides in COURSES:
        for ms in LATENCIES_MS:
            res = run(out / key / "latency" / f"{ms:g}ms", "dlc_mu0p3_fault_m4_sosmc",
                      overrides | {"ecu.link.latency_ms": ms})
            rows.append(latency_row(course, ms, res))
            print(f"{course}, latency {ms:g} ms: {rows[-1]}", flush=True)
    latency_plot(rows, out / "latency.png")
    return rows


def latency_row(course: str, ms: float, res) -> dict:
    m = res.metrics["metrics"]
    return {"course": course, "latency_ms": ms, "status": res.status,
            "path_deviation_max_m": m["path_deviation_max"]["value"],
            "path_deviation_rms_m": m["path_deviation_rms"]["value"],
            "peak_sideslip_rad": m["peak_sideslip"]["value"], "cone_hits": m["cone_hits"]["value"]}


def latency_plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(COURSES), figsize=(11, 4), squeeze=False)
    for ax, (course, _, _) in zip(axes[0], COURSES):
        mine = [r for r in rows if r["course"] == course]
        lat = [r["latency_ms"] for r in mine]
        ax.plot(lat, [r["path_deviation_max_m"] for r in mine], "o-", label="max")
        ax.plot(lat, [r["path_deviation_rms_m"] for r in mine], "s--", label="RMS")
        ax.set_xlabel("added loop latency [ms]")
        ax.set_ylabel("path deviation [m]")
        ax.set_title(course, fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle("M4 lost at 4 s, DLC 72 km/h, mu 0.3, MPC + SOSMC + DOB")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def latency_table(rows: list[dict]) -> str:
    return markdown_table(["course", "added latency [ms]", "path dev. max [m]", "path dev. RMS [m]", "peak beta [rad]",
                           "cones", "status"],
                          [[r["course"], f"{r['latency_ms']:g}", f"{r['path_deviation_max_m']:.2f}", f"{r['path_deviation_rms_m']:.2f}",
                            f"{r['peak_sideslip_rad']:.3f}", f"{r['cone_hits']:.0f}", r["status"]] for r in rows])


def claims_table(items) -> str:
    return markdown_table(["claim", "measured", "verdict"],
                          [[c, text, "holds" if ok else "does not hold"] for c, text, ok in items])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="runs/path_fault_study")
    ap.add_argument("--no-chil", action="store_true", help="skip the controller-in-the-loop runs over UDP")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = ("# Seed 003 on the 14-DOF plant: MPC path following and SMC fault-tolerant control\n\n"
            "DLC 72 km/h, mu 0.3, seed003_ev. One tuning per controller (its stack file). Fault factors: "
            "estimated = the ECU's motor_fault estimator, oracle = the true schedule given as calibration.\n")
    result = {"courses": {}}
    for course, key, overrides in COURSES:
        rows = run_cases(out / key, overrides)
        verdicts = claims(rows)
        result["courses"][course] = {"runs": rows, "claims": [{"claim": c, "measured": t, "holds": ok}
                                                              for c, t, ok in verdicts]}
        text += (f"\n## {course}: cases and configurations\n\n" + cases_table(rows) +
                 "\n### Claims on this course (estimated fault factors)\n\n" + claims_table(verdicts))
    result["latency"] = latency = latency_sweep(out)
    text += ("\n## Added loop latency, M4 case, MPC + SOSMC + DOB\n\n" + latency_table(latency) +
             "\n![latency](latency.png)\n")
    if not args.no_chil:
        result["chil"] = chil = controller_in_the_loop(out)
        text += chil_text(chil)
    (out / "study.md").write_text(text)
    (out / "study.json").write_text(json.dumps(result, indent=1, default=float))
    print(text)
    return 0


def controller_in_the_loop(out: Path) -> dict:
    """The no-fault case with MPC + SOSMC over UDP: lock-step against in process (every channel
    but the wall-clock ``ecu.*`` ones compared bit for bit), real time (commands late or lost),
    and the ECU's compute time per tick against the seed's 10 ms period (Raspberry Pi 4B)."""
    from vehsim.ecu_remote import RemoteOptions
    name = "dlc_72_mu0p3_sosmc"
    local = run(out / "chil" / "inprocess", name, {})
    udp = run(out / "chil" / "udp_lockstep", name, {}, ecu="udp")
    compared = [c for c in local.channels if not c.startswith("ecu.")]
    differ = [c for c in compared if c not in udp.channels
              or local[c].tobytes() != udp[c].tobytes()]
    # real time is at the mercy of the machine (a shared 2-vCPU VM here): three runs, each reported
    realtime = [run(out / "chil" / f"udp_realtime_{i}", name, {}, ecu="udp", ecu_options=RemoteOptions(realtime=True))
                for i in range(1, 4)]
    total = tick_compute_us(local, 0.01)
    tick = {"mean": float(np.mean(total)), "p99": float(np.percentile(total, 99)), "max": float(np.max(total))}
    return {"lock-step over UDP vs in process": f"{len(compared) - len(differ)} of {len(compared)} channels "
                                                f"bit-identical" + (f"; differ: {differ[:5]}" if differ else ""),
            "lock-step round trip per frame [us]": _rtt_text(udp.metrics.get("ecu_link", {})),
            "real time (1x), three runs": "; ".join(_realtime_text(r) for r in realtime),
            "ECU compute per 10 ms tick (all plug-ins, in process) [us]":
                f"mean {tick['mean']:.0f}, p99 {tick['p99']:.0f}, max {tick['max']:.0f}: "
                f"margin to 10 ms {100 * (1 - tick['p99'] / 1e4):.0f} % at p99",
            "identical": not differ}


def _realtime_text(res) -> str:
    link = res.metrics.get("ecu_link", {})
    keys = ("frames_sent", "replies", "applied", "late", "skipped", "lost", "overruns")
    return (f"{res.status}, wall {res.wall_time:.2f} s: " + ", ".join(f"{k} {link.get(k)}" for k in keys) +
            f", round trip p99 {link.get('rtt_us', {}).get('p99', math.nan) / 1e3:.1f} ms")


def _rtt_text(link: dict) -> str:
    return ", ".join(f"{k} {v:.0f}" for k, v in link.get("rtt_us", {}).items())


def chil_text(chil: dict) -> str:
    return "\n## Controller in the loop over UDP\n\n" + "\n".join(
        f"- {k}: {v}" for k, v in chil.items() if k != "identical") + "\n"


if __name__ == "__main__":
    sys.exit(main())
