"""The traction study's second half (scenarios/traction_study.py): seed 002's quarter-vehicle
reproductions, the slip estimate without vehicle speed against truth, and the report (tables,
claims and targets judged holds / does not hold)."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

import vehsim
from vehsim.derived import wheel_slip_ratio
from vehsim.output import markdown_table
from vehsim.paths import SCENARIOS_DIR
from vehsim.vehicle import load_vehicle

WHEELS = ("fl", "fr", "rl", "rr")
WHEEL_Y = load_vehicle("seed000_ev").wheel_xy[:, 1]     # launch_ice's car
SLIP_TOLERANCE = 0.05
BOUND_TOLERANCE = 0.10
MFC_SLIP_CLAIM = 0.4          # seed 002 2.5.4: "with a gain of Kp = 20 and time constant 0.1 the slip ratio <= 0.4"
ORDERS_OF_MAGNITUDE = 0.1     # "several orders of magnitude lower": at least one, a factor 10

# ---- seed 002 section 3.3: the quarter vehicle -----------------------------------------------

MTTE = "traction_mtte"
STEP_CASES = (("100 N m per wheel (the seed's)", 400.0, 3.1), ("500 N m per wheel", 2000.0, 10.4))
RAMP_MODES = (("uncontrolled", None, {}),
              ("MTTE, switched on with the demand (naive)", MTTE, {"start_up": "naive"}),
              ("MTTE, switched on at 1 s (seed)", MTTE, {"start_up": "delayed", "switch_on_time": 1.0}),
              ("MTTE, switched on at 5 s (seed)", MTTE, {"start_up": "delayed", "switch_on_time": 5.0}),
              ("MTTE, switched on at 10 s (seed)", MTTE, {"start_up": "delayed", "switch_on_time": 10.0}),
              ("MTTE, armed on leaving adhesion (the fix)", MTTE, {}))


def _run(where: Path, base: str, overrides: dict):
    return vehsim.run(vehsim.load_scenario(SCENARIOS_DIR / f"{base}.toml", **overrides), where)


def _layer(stack: str | None, options: dict) -> dict:
    """Overrides that install ``stack`` (scenarios/stacks/<stack>.toml) with its last layer's
    ``options`` changed (the tables themselves, so the change is explicit in the run's copy)."""
    if stack is None:
        return {}
    tables = tomllib.loads((SCENARIOS_DIR / "stacks" / f"{stack}.toml").read_text())
    layers = [dict(layer) for layer in tables["controllers"]]
    layers[-1]["options"] = dict(layers[-1].get("options", {})) | options
    return {"estimators": tables.get("estimators", []), "controllers": layers}


def _front(res, name: str) -> np.ndarray:
    return 0.5 * (res[f"{name}_fl"] + res[f"{name}_fr"])


def quarter_car_runs(out: Path) -> dict:
    """Seed 002 3.3.2 (torque step, mu 1 -> 0.3 at 2 s) uncontrolled / MTTE / MFC, and 3.3.1
    (100 N m/s ramp on mu 0.3) with MTTE switched on in each way."""
    step = []
    for label, torque, x0 in STEP_CASES:
        for config, stack in (("uncontrolled", None), ("MTTE", MTTE), ("MFC", "traction_mfc")):
            res = _run(out / "step" / f"{int(torque)}" / config.lower(), "quarter_car_mu_step",
                       {"driver.options.torque.amplitude": torque, "road.friction.zones[0].x0": x0}
                       | ({"stack": stack} if stack else {}))
            t = res["t"]
            after = t >= 2.5
            step.append({"case": label, "config": config, "status": res.status,
                         "front_slip_max_after_2s": float(np.max(_front(res, "kappa")[t >= 2.0])),
                         "front_slip_mean_2p5_5s": float(np.mean(_front(res, "kappa")[after])),
                         "front_torque_mean_2p5_5s": float(np.mean(_front(res, "torque_motor")[after])),
                         "front_fx_mean_2p5_5s": float(np.mean(_front(res, "fx")[after])),
                         "speed_5s": float(res["speed"][-1])})
    ramp = []
    for k, (label, stack, options) in enumerate(RAMP_MODES):
        res = _run(out / "ramp" / f"mode_{k}", "quarter_car_ramp", _layer(stack, options))
        t = res["t"]
        ramp.append({"config": label, "status": res.status, **_ramp_figures(res, t)})
    return {"step": step, "ramp": ramp}


def _ramp_figures(res, t) -> dict:
    """Front-wheel figures of the ramp: torque at 3 s (before mu 0.3's limit), the slip and
    torque over the last 2 s, the road's limit r mu Fz (from the tyre's force at that time)."""
    at3 = int(np.searchsorted(t, 3.0))
    last = t >= t[-1] - 2.0
    demand = 100.0 * min(3.0, 4.0)
    return {"front_torque_at_3s": float(_front(res, "torque_motor")[at3]), "demand_at_3s": demand,
            "front_slip_last_2s": float(np.mean(_front(res, "kappa")[last])),
            "front_torque_last_2s": float(np.mean(_front(res, "torque_motor")[last])),
            "front_fx_last_2s": float(np.mean(_front(res, "fx")[last])),
            "speed_end": float(res["speed"][-1])}


# ---- the slip estimate without vehicle speed -------------------------------------------------



ESTIMATORS = (("eq 2.16 as written (torque share, no rolling resistance)", {"mass_share": "torque"}),
              ("(2'): the rigid car's force share and rolling resistance (default)", {}),
              ("(2') with the re-anchoring in adhesion", {"re_anchor": True}))


def estimator_runs(out: Path) -> list[dict]:
    """The slip-rate estimate against the plant's slip in the production_drive sensors
    (16384-count resolver at 1 kHz), on ice from 36 km/h: 1600 N m spin the wheels for 0.5 s,
    then -160 N m of regeneration: they re-adhere within about a second and brake gently, the
    wheel speeds falling (the case of the offset: eq 2.16's error grows as omega falls)."""
    rows = []
    for k, (label, options) in enumerate(ESTIMATORS):
        overrides = {"duration": 4.0, "initial.speed_kph": 36.0,
                     "driver.options.torque": [{"kind": "step", "amplitude": 1600.0},
                                               {"kind": "step", "amplitude": -1760.0, "start": 0.5}],
                     "estimators": [{"id": "sre", "name": "slip_rate_estimate", "options": options}]}
        res = _run(out / f"estimator_{k}", "launch_ice", overrides)
        rows.append({"config": label, "status": res.status, **_estimate_errors(res)})
    return rows


def _estimate_errors(res) -> dict:
    """In eq 2.15's bounded form (the ISO slip of a spinning wheel is unbounded): RMS of
    estimate - truth while spinning (0.1-0.5 s), and after re-adhesion (from 2.5 s) the RMS
    and the mean |error| of the last 0.5 s (the offset, still growing)."""
    t = res["t"]
    spin, late, end = (t >= 0.1) & (t < 0.5), t >= 2.5, t >= 3.5
    truth = wheel_slip_ratio(res.channels, WHEEL_Y)
    err = np.stack([res[f"est.sre.slip_{w}"] for w in WHEELS], axis=1) - truth
    return {"rms_while_spinning": float(np.sqrt(np.mean(err[spin] ** 2))),
            "rms_after_readhesion": float(np.sqrt(np.mean(err[late] ** 2))),
            "offset_last_0p5s": float(np.mean(np.abs(err[end]))),
            "truth_slip_after_readhesion": float(np.mean(np.abs(truth[late])))}


# ---- the report ------------------------------------------------------------------------------

def _f(x, digits=3) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}"


def cases_table(rows: list[dict]) -> str:
    head = ["car", "case", "config", "peak slip", "gap to optimum", "gap above 2 m/s", "t to 50 km/h / stop [s or m]",
            "bound", "to bound", "traction eff.", "lat. dev. [m]", "heading [deg]", "yaw err RMS [deg/s]",
            "chattering [N m/s]", "status"]
    body = []
    for r in rows:
        key = r.get("stopping_distance", r.get("time_to_target_speed"))
        body.append([r["car"], r["case"], r["config"], _f(r["peak_slip"]), _f(r["slip_gap_to_optimum"]),
                     _f(r["slip_gap_above_2_m_s"]),
                     _f(key, 2), _f(r["bound"], 2), _f(r["to_bound"], 2), _f(r["traction_efficiency"], 2),
                     _f(r["lateral_deviation"], 2), _f(math.degrees(r["heading_change"]), 1),
                     _f(math.degrees(r["yaw_rate_error_rms"]), 1), _f(r["torque_chattering"], 0), r["status"]])
    return markdown_table(head, body)


def _pick(rows, car, case, config) -> dict | None:
    for r in rows:
        if r["car"] == car and r["case"] == case and r["config"] == config:
            return r
    return None


def claims(rows: list[dict], quarter: dict, estimate: list[dict]) -> list[tuple[str, str, bool]]:
    out = []
    cars = sorted({r["car"] for r in rows})
    controllers = [c for c in ("MTTE", "MFC", "slip control", "threshold ABS", "slip ABS")
                   if any(r["config"] == c for r in rows)]
    for c in controllers:
        mine = [r for r in rows if r["config"] == c]
        worst = max(mine, key=lambda r: r["slip_gap_to_optimum"])
        out.append((f"target: {c}: peak slip after 0.3 s within {SLIP_TOLERANCE} of the tyre's optimum "
                    f"on every surface", f"worst {worst['slip_gap_to_optimum']:.3f} ({worst['car']}, {worst['case']}); "
                    f"{sum(r['slip_gap_to_optimum'] <= SLIP_TOLERANCE for r in mine)} of {len(mine)} runs within",
                    worst["slip_gap_to_optimum"] <= SLIP_TOLERANCE))
        fast = [r for r in mine if math.isfinite(r["slip_gap_above_2_m_s"])]
        if fast:
            worst = max(fast, key=lambda r: r["slip_gap_above_2_m_s"])
            out.append((f"the same above 2 m/s ({c}; not the issue's window: where a 0.38 rad/s resolver "
                        f"quantum is a slip below 0.06)", f"worst {worst['slip_gap_above_2_m_s']:.3f} ({worst['car']}, "
                        f"{worst['case']}); {sum(r['slip_gap_above_2_m_s'] <= SLIP_TOLERANCE for r in fast)} of "
                        f"{len(fast)} runs within", worst["slip_gap_above_2_m_s"] <= SLIP_TOLERANCE))
    for car in cars:
        for c in ("MTTE", "MFC", "slip control"):
            r = _pick(rows, car, "launch, ice", c)
            if r:
                out.append((f"target: {car}, {c}: launch on ice reaches 50 km/h within 10 % of the friction-limited "
                            f"time", f"{_f(r['time_to_target_speed'], 2)} s against {r['bound']:.2f} s "
                            f"({_f(r['to_bound'], 2)} x)", bool(r["to_bound"] <= 1 + BOUND_TOLERANCE)))
        for c in ("threshold ABS", "slip ABS"):
            r = _pick(rows, car, "ABS stop from 100 km/h, dry", c)
            if r:
                out.append((f"target: {car}, {c}: stop from 100 km/h on dry within 10 % of v^2 / (2 mu_peak g)",
                            f"{_f(r['stopping_distance'], 1)} m against {r['bound']:.1f} m ({_f(r['to_bound'], 2)} x)",
                            bool(r["to_bound"] <= 1 + BOUND_TOLERANCE)))
            r, locked = (_pick(rows, car, "ABS stop from 100 km/h, dry, steer at 1 s", c),
                         _pick(rows, car, "ABS stop from 100 km/h, dry, steer at 1 s", "locked"))
            if r and locked:
                out.append((f"target: {car}, {c}: steerable during ABS braking (yaw rate follows a steer input)",
                            f"yaw rate / reference {_f(r.get('yaw_gain'), 2)} (locked: {_f(locked.get('yaw_gain'), 2)})",
                            bool(r.get("yaw_gain", 0.0) >= 0.5 > locked.get("yaw_gain", 1.0))))
    mfc = [r for r in rows if r["config"] == "MFC" and "ice" in r["case"]]
    if mfc:
        peak = max(r["peak_slip"] for r in mfc)
        out.append(("seed 002 2.5.4 (Hori 2004): MFC with Kp 20, tau 0.1 s keeps the slip <= 0.4 accelerating on low mu",
                    f"peak slip after 0.3 s on ice {peak:.3f}", peak <= MFC_SLIP_CLAIM))
    mt = [r for r in rows if r["config"] == "MTTE"]
    mf = [r for r in rows if r["config"] == "MFC"]
    if mt and mf:
        a, b = np.median([r["torque_chattering"] for r in mt]), np.median([r["torque_chattering"] for r in mf])
        out.append(("seed 002 2.5.4 (Yin 2009): MFC controls slip only with a gain that makes its torque unstable "
                    "(more torque chattering than MTTE)", f"median chattering MFC {b:.0f} N m/s, MTTE {a:.0f} N m/s", b > a))
    out += _quarter_claims(quarter) + _estimate_claims(estimate)
    return out


def _quarter_claims(quarter: dict) -> list[tuple[str, str, bool]]:
    ramp = {r["config"]: r for r in quarter["ramp"]}
    naive = ramp["MTTE, switched on with the demand (naive)"]
    fix = ramp["MTTE, armed on leaving adhesion (the fix)"]
    road = ramp["uncontrolled"]
    delayed = [r for k, r in ramp.items() if "(seed)" in k]
    out = [("seed 002 3.3.1: MTTE switched on with the demand limits the torque to orders of magnitude below "
            "what the road transmits", f"front torque at 3 s {naive['front_torque_at_3s']:.1f} N m against "
            f"{fix['front_torque_at_3s']:.1f} N m with the fix ({road['front_torque_at_3s']:.1f} uncontrolled)",
            naive["front_torque_at_3s"] <= ORDERS_OF_MAGNITUDE * fix["front_torque_at_3s"]),
           ("seed 002 3.3.1: MTTE converges to an optimum slip whatever its switch-on time (1, 5, 10 s)",
            ", ".join(f"{_f(r['front_slip_last_2s'])}" for r in delayed) + " (front slip, last 2 s)",
            all(abs(r["front_slip_last_2s"] - delayed[0]["front_slip_last_2s"]) <= SLIP_TOLERANCE for r in delayed)),
           ("fix: armed on leaving adhesion, the torque follows the ramp while the tyre adheres",
            f"{fix['front_torque_at_3s']:.1f} of {fix['demand_at_3s']:.0f} N m at 3 s",
            fix["front_torque_at_3s"] >= 0.9 * road["front_torque_at_3s"])]
    return out


def _estimate_claims(estimate: list[dict]) -> list[tuple[str, str, bool]]:
    if not estimate:
        return []
    seed, adopted, anchored = estimate
    return [("seed 002 2.5.2 (Fujii 2007): the slip-rate estimate tracks the slip apart from an offset after "
             "re-adhesion", f"eq 2.16 as written: RMS {seed['rms_while_spinning']:.4f} while spinning, "
             f"{seed['rms_after_readhesion']:.4f} after re-adhesion, {seed['offset_last_0p5s']:.4f} in the last 0.5 s "
             f"(truth slip there {seed['truth_slip_after_readhesion']:.4f})",
             seed["rms_after_readhesion"] > 2.0 * seed["rms_while_spinning"]),
            ("remedy adopted, (2'): the offset after re-adhesion halved or better",
             f"RMS after re-adhesion {adopted['rms_after_readhesion']:.4f} against {seed['rms_after_readhesion']:.4f}; "
             f"with the re-anchoring {anchored['rms_after_readhesion']:.4f}",
             adopted["rms_after_readhesion"] < 0.5 * seed["rms_after_readhesion"])]


def report(rows: list[dict], quarter: dict, estimate: list[dict]) -> str:
    parts = ["# Traction control and ABS on the 14-DOF plant (seed 002 sections 2.5, 3.3, 4)", "",
             "## Cases, each controller against the uncontrolled car", "", cases_table(rows), "",
             "## Seed 002 3.3.2: torque step, mu 1 -> 0.3 under the front wheels at 2 s (quarter_car_ref)", "",
             markdown_table(list(quarter["step"][0]), [[_f(v) if isinstance(v, float) else v for v in r.values()]
                                                      for r in quarter["step"]]), "",
             "## Seed 002 3.3.1: the MTTE start-up problem, 100 N m/s ramp on mu 0.3", "",
             markdown_table(list(quarter["ramp"][0]), [[_f(v) if isinstance(v, float) else v for v in r.values()]
                                                      for r in quarter["ramp"]]), ""]
    if estimate:
        parts += ["## The slip estimate without vehicle speed (eq 2.16) against truth, production_drive sensors", "",
                  markdown_table(list(estimate[0]), [[_f(v) if isinstance(v, float) else v for v in r.values()]
                                                     for r in estimate]), ""]
    parts += ["## Claims and targets", "", markdown_table(["claim", "measured", "holds"],
                                                          [[c, m, "holds" if ok else "does not hold"]
                                                           for c, m, ok in claims(rows, quarter, estimate)]), ""]
    return "\n".join(parts)
