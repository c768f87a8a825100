"""The metrics a run adds for its course and manoeuvre (and the ones every run gets).

Called by :func:`vehsim.run` after the simulation; reads only the recorded channels and the
scenario, so it works the same on a run loaded back from its Parquet file.
"""

from __future__ import annotations

import math

import numpy as np

from vehsim import metrics as mx
from vehsim.channels import UNITS, estimate_truth_pairs
from vehsim.derived import start_mu
from vehsim.manoeuvres import fmvss126, iso3888, iso4138, iso7401
from vehsim.scenario import Scenario


def _finite(t: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ok = np.isfinite(u)
    return t[ok], u[ok]


# |estimate - truth| below which an estimate counts as converged, by the truth's unit
CONVERGED_WITHIN = {"-": 0.05, "rad": math.radians(0.5), "rad/s": 0.01, "m/s": 0.2, "m/s^2": 0.2, "N": 200.0}


def estimator_metrics(t: np.ndarray, ch: dict[str, np.ndarray]) -> dict:
    """For every estimate with a truth channel (``vehsim.channels.estimate_truth_pairs``):
    ``<est>_error_max`` / ``_error_rms`` and ``_convergence_time`` (from the first estimate on,
    threshold :data:`CONVERGED_WITHIN` of the truth's unit, else 5 % of its largest |value|)."""
    out: dict[str, dict] = {}
    for est, truth in estimate_truth_pairs(ch):
        ok = np.isfinite(ch[est])
        if not np.any(ok):
            continue
        unit = UNITS.get(truth, "-")
        threshold = CONVERGED_WITHIN.get(unit, 0.05 * float(np.max(np.abs(ch[truth]))))
        t0 = float(t[ok][0])
        m = mx.estimator_error(t[ok], ch[est][ok], ch[truth][ok], threshold, unit, t_from=t0)
        stem = est.replace(".", "_")
        out |= {f"{stem}_{k.removeprefix('estimator_')}": v for k, v in m.items()}
    return out


def manoeuvre_metrics(scenario: Scenario, ch: dict[str, np.ndarray],
                      ok: bool = True) -> tuple[dict, dict | None, list[int]]:
    """The metrics added to ``run_metrics``: always chattering of each ``cmd.torque_*``,
    steering effort, yaw-rate error against the derived channel ``yaw_rate_ref`` (seed 000
    eqs 29-31, :func:`vehsim.derived.yaw_rate_ref`; evaluated where vx > 1 m/s), estimator
    errors, peak sideslip; with a
    ``[track]``, cone hits, path deviation over the coned length and pass/fail; with a
    ``[manoeuvre]``, that standard's metrics. Returns (metrics, track info for metrics.json,
    indices of the cones hit). A manoeuvre whose metrics cannot be computed (e.g. a run that
    stopped early) records the reason in ``metrics.json["manoeuvre"]["error"]``.
    """
    if ch["t"].size < 2:
        return {}, None, []
    out = _every_run(scenario, ch)
    track, track_info, hit_cones = _track_metrics(scenario, ch, ok)
    out |= track
    m = scenario.file.manoeuvre
    info: dict = {"kind": m.kind}
    try:
        kind = _BY_KIND.get(m.kind)
        if kind is not None:
            metrics, extra = kind(scenario, ch, out)
            out |= metrics
            info |= extra
    except ValueError as exc:
        info["error"] = str(exc)
    out["_manoeuvre_info"] = info
    return out, track_info, hit_cones


def _every_run(scenario: Scenario, ch: dict[str, np.ndarray]) -> dict:
    """Chattering of the torque commands, steering effort, yaw-rate error, peak sideslip,
    estimator errors."""
    out: dict[str, dict] = {}
    t = ch["t"]
    for w in ("fl", "fr", "rl", "rr"):
        name = f"cmd.torque_{w}"
        if name in ch:
            out[f"chattering_cmd_torque_{w}"] = mx.chattering_index(*_finite(t, ch[name]), "N m")
    swa = ch.get("driver.steering_wheel_angle")
    if swa is not None:
        out["steering_effort"] = mx.steering_effort(*_finite(t, swa))
    r_ref = ch.get("yaw_rate_ref")        # derived channel (vehsim.derived), when steering was recorded
    if r_ref is not None:
        mu0 = start_mu(scenario, ch)
        mask = (ch["vx"] > 1.0) & np.isfinite(r_ref)
        out |= mx.yaw_rate_error(ch["yaw_rate"], np.where(mask, r_ref, 0.0), mask)
        out["yaw_reference_mu"] = {"value": mu0, "unit": "-"}
    out["peak_sideslip"] = mx.peak_sideslip(ch["beta"])
    out |= estimator_metrics(t, ch)
    return out


def _track_metrics(scenario: Scenario, ch: dict[str, np.ndarray], ok: bool) -> tuple[dict, dict | None, list[int]]:
    """With a cone course: hits, path deviation over the coned length, completed / passed,
    entry speed; the track info for metrics.json; the cones hit."""
    lay = scenario.track_layout()
    if lay is None:
        return {}, None, []
    out: dict[str, dict] = {}
    t, x, y, yaw = ch["t"], ch["x"], ch["y"], ch["yaw"]
    body = scenario.vehicle.body
    foot = iso3888.Footprint.of_body(body.length, body.width)
    hits = lay.cone_hits(t, x, y, yaw, foot)
    out |= lay.as_metrics(hits)
    on = (x >= lay.x0) & (x <= lay.x_end)
    completed = bool(np.any(x >= lay.x_end))
    if np.count_nonzero(on) >= 1:
        out |= mx.path_deviation(x[on], y[on], scenario.track().path)
    passed = ok and completed and not hits
    out["track_completed"] = {"value": float(completed), "unit": "-"}
    out["track_passed"] = {"value": float(passed), "unit": "-"}
    out["entry_speed"] = {"value": float(np.interp(lay.x0, x, ch["speed"])) if completed or np.any(x >= lay.x0)
                          else math.nan, "unit": "m/s"}
    info = {"kind": scenario.file.track.kind, "standard": lay.standard,
            "vehicle_width": lay.vehicle_width, "x0": lay.x0, "length": lay.length,
            "n_cones": int(len(lay.cones)), "passed": passed, "completed": completed,
            "footprint": {"length": foot.length, "width": foot.width, "cg_to_front": foot.cg_to_front},
            "cone_hits": [{"cone": h.cone, "section": h.section, "side": h.side,
                           "x": h.x, "y": h.y, "t": h.t} for h in hits]}
    return out, info, [h.cone for h in hits]


def _steering(ch: dict[str, np.ndarray]) -> np.ndarray:
    swa = ch.get("driver.steering_wheel_angle")
    if swa is None:
        raise ValueError("no driver.steering_wheel_angle channel")
    return np.nan_to_num(swa)


def _step_steer(scenario, ch, out):
    m = scenario.file.manoeuvre
    res = iso7401.step_steer_metrics(ch["t"], _steering(ch), ch["yaw_rate"], ch["ay"], m.steady_window)
    return res.as_metrics() | {"step_t0": {"value": res.t0, "unit": "s"}}, {}


def _sine_with_dwell(scenario, ch, out):
    m, vehicle = scenario.file.manoeuvre, scenario.vehicle
    d = _steering(ch)
    a = math.radians(m.a_deg)
    amp = float(np.max(np.abs(d)))
    crit = fmvss126.SwdCriteria.for_gvwr(m.gvwr if m.gvwr is not None else vehicle.mass.total)
    res = fmvss126.sine_with_dwell_metrics(ch["t"], d, ch["yaw_rate"], ch["x"], ch["y"], amplitude=amp,
                                           a=a, criteria=crit)
    metrics = res.as_metrics() | {
        "swd_a": {"value": a, "unit": "rad"},
        "swd_amplitude_over_a": {"value": amp / a, "unit": "-"},
        "swd_passed_stability": {"value": float(res.passed_stability), "unit": "-"},
        "swd_passed_responsiveness": {
            "value": math.nan if res.passed_responsiveness is None else float(res.passed_responsiveness),
            "unit": "-"}}
    return metrics, {"a_deg": m.a_deg, "amplitude_deg": math.degrees(amp), "passed": res.passed,
                     "displacement_min": crit.displacement_min}


def _steady_state_circular(scenario, ch, out):
    m, vehicle = scenario.file.manoeuvre, scenario.vehicle
    fit = iso4138.circular_driving_metrics(
        ch["t"], _steering(ch), ch["ay"], ch["yaw_rate"], ch["vx"],
        wheelbase=vehicle.wheelbase, steering_ratio=vehicle.steering.ratio,
        ay_range=(m.ay_min, m.ay_max), t_from=m.t_settle)
    metrics = fit.as_metrics() | {"understeer_fit_r_squared": {"value": fit.r_squared, "unit": "-"},
                                  "understeer_fit_samples": {"value": float(fit.samples), "unit": "-"}}
    return metrics, {"ay_range": list(fit.ay_range)}


def _lane_change(scenario, ch, out):
    t = ch["t"]
    metrics = {"lane_change_lateral_offset":
               mx.braking_deviation(t, ch["x"], ch["y"], ch["yaw"], float(t[0]))["lateral_deviation"]}
    info = {"passed": bool(out["track_passed"]["value"])} if scenario.track_layout() is not None else {}
    return metrics, info


def _braking(scenario, ch, out):
    m = scenario.file.manoeuvre
    t, x, y, yaw = ch["t"], ch["x"], ch["y"], ch["yaw"]
    t_brake = m.t_brake
    if t_brake is None:
        brake = np.nan_to_num(ch.get("driver.brake_pressure", np.zeros_like(t)))
        torque = np.nan_to_num(ch.get("driver.torque", np.zeros_like(t)))
        on = np.nonzero((brake > 1e-6) | (torque < 0.0))[0]
        if on.size == 0:
            raise ValueError("no braking found (no brake pressure, no negative torque); "
                             "set manoeuvre.t_brake")
        t_brake = float(t[on[0]])
    metrics = {"t_brake": {"value": t_brake, "unit": "s"},
               "stopping_distance": mx.stopping_distance(t, x, y, ch["speed"], t_brake, m.v_stop)}
    # deviation where the car stops (a car standing still can still turn on the spot in the
    # record's remaining time); the end of the record if it never stops
    t_stop = mx.first_crossing(t, ch["speed"], m.v_stop, t_from=t_brake, rising=False)
    metrics["t_stop"] = {"value": t_stop, "unit": "s"}
    metrics |= mx.braking_deviation(t, x, y, yaw, t_brake, t_stop if np.isfinite(t_stop) else None)
    t_end = t_stop if np.isfinite(t_stop) else float(t[-1])
    t_slow = mx.first_crossing(t, ch["speed"], m.slip_speed_floor, t_from=t_brake, rising=False)
    t_slip_end = min(t_end, t_slow) if np.isfinite(t_slow) else t_end
    metrics |= _wheel_slip_metrics(ch, t_brake + m.slip_settle, t_brake, t_end, np.ones(4, bool), t_slip_end)
    return metrics, {}


def _wheels(ch: dict, quantity: str) -> np.ndarray:
    """(n, 4) of ``<quantity>_fl fr rl rr``."""
    return np.stack([ch[f"{quantity}_{w}"] for w in ("fl", "fr", "rl", "rr")], axis=1)


def _wheel_slip_metrics(ch: dict, t_settled: float, t0: float, t1: float, wheels: np.ndarray,
                        t_slip_end: float | None = None) -> dict:
    """Peak slip from ``t_settled`` to ``t_slip_end`` (default ``t1``), traction efficiency of
    ``wheels`` over [t0, t1]. The slip's first moments (a wheel spinning up on a car at rest has
    an ISO slip without bound) are the controller's reaction time, so the peak is counted after
    them."""
    t = ch["t"]
    out = mx.peak_slip(t, _wheels(ch, "kappa"), t_settled, t1 if t_slip_end is None else t_slip_end)
    out["traction_efficiency"] = mx.traction_efficiency(
        t, _wheels(ch, "fx"), _wheels(ch, "fz"), _wheels(ch, "mu_road"), wheels, t0, t1)
    return out


def _launch(scenario, ch, out):
    """Time and distance from the launch to ``v_target``, wheel-slip metrics of the driven
    wheels until then (or the end of the record), lateral deviation and heading change."""
    m = scenario.file.manoeuvre
    t, x, y = ch["t"], ch["x"], ch["y"]
    t_start = m.t_start
    if t_start is None:
        on = np.nonzero(np.nan_to_num(ch.get("driver.torque", np.zeros_like(t))) > 0.0)[0]
        if on.size == 0:
            raise ValueError("no launch found (no positive torque demand); set manoeuvre.t_start")
        t_start = float(t[on[0]])
    t_target = mx.first_crossing(t, ch["speed"], m.v_target, t_from=t_start)
    reached = bool(np.isfinite(t_target))
    t_end = t_target if reached else float(t[-1])
    metrics = {"t_start": {"value": t_start, "unit": "s"},
               "time_to_target_speed": {"value": t_target - t_start if reached else np.nan, "unit": "s"},
               "distance_to_target_speed": {
                   "value": mx.path_length(t, x, y, t_start, t_target) if reached else np.nan, "unit": "m"},
               "target_speed": {"value": m.v_target, "unit": "m/s"}}
    metrics |= mx.braking_deviation(t, x, y, ch["yaw"], t_start)
    metrics |= _wheel_slip_metrics(ch, t_start + m.slip_settle, t_start, t_end,
                                   scenario.vehicle.motor.wheel_mask > 0)
    return metrics, {"reached_target_speed": reached}


# manoeuvre kind -> (scenario, channels, metrics so far) -> (its metrics, its info)
_BY_KIND = {"step_steer": _step_steer, "sine_with_dwell": _sine_with_dwell,
            "steady_state_circular": _steady_state_circular, "lane_change": _lane_change,
            "braking": _braking, "launch": _launch}
