"""What a run's recording says about its result: the metrics panel (status, pass / fail, the
test's key figures in engineering units, every metric) and the events (motor faults, cone
hits, controller interventions, the failure) on a state timeline, in a text log and in 3D.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr

from vehsim.channels import WHEEL_SUFFIXES as WHEELS
from vehsim.channels import display_unit, split_wheel
from vehsim.rerun_log.stream import time_column

METRICS_ENTITY = "review/metrics"
EVENTS_ROOT = "events"
EVENT_LOG = "events/log"
EVENT_MARKERS = "world/events"

# the key figures of each page, in the order shown (metric name, what it is)
KEY_METRICS: dict[str, tuple[tuple[str, str], ...]] = {
    "handling": (("track_passed", "course passed"), ("cone_hits", "cones hit"), ("path_deviation_max", "path deviation, max"),
                 ("entry_speed", "entry speed"), ("max_abs_yaw_rate", "yaw rate, max"),
                 ("yaw_rate_error_rms", "yaw-rate error, RMS"), ("yaw_rate_error_max", "yaw-rate error, max"),
                 ("peak_sideslip", "sideslip, peak"), ("max_abs_ay", "lateral acceleration, max"),
                 ("phase_plane_time_outside", "time outside the stability band")),
    "braking": (("stopping_distance", "stopping distance"), ("t_stop", "time to stop"),
                ("lateral_deviation", "lateral deviation"), ("heading_change", "heading change"),
                ("peak_slip", "slip ratio, peak"), ("max_abs_yaw_rate", "yaw rate, max"), ("t_brake", "braking from")),
    "traction": (("time_to_target_speed", "time to target speed"), ("distance_to_target_speed", "distance to target speed"),
                 ("peak_slip", "slip ratio, peak"), ("traction_efficiency", "traction efficiency"),
                 ("lateral_deviation", "lateral deviation"), ("heading_change", "heading change")),
}


@dataclass(frozen=True)
class Event:
    """Something that happened at ``time`` [s]: its ``kind`` (fault, cone, intervention, failure),
    the state it leaves (``state``, for the state timeline of ``lane``) and where (x, y) [m]."""
    time: float
    kind: str
    lane: str
    state: str
    text: str
    xy: tuple[float, float] | None = None


_YES_NO = ("track_passed", "track_completed", "passed")


def _fmt(value, unit: str, name: str = "") -> str:
    if isinstance(value, bool) or (name in _YES_NO and value in (0, 1, 0.0, 1.0)):
        return "yes" if value else "no"
    if not isinstance(value, (int, float)) or value is None:
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return "-"
    shown, factor = display_unit("", unit) if unit else ("", 1.0)
    v = value * factor
    text = f"{v:.0f}" if abs(v) >= 1000 else f"{v:.4g}"
    return f"{text} {shown}".strip() if shown not in ("-", "") else text


def metrics_markdown(metrics: Mapping, page: str, events: Sequence[Event] = ()) -> str:
    """The metrics panel: the run's status and result, the page's key figures, the events and
    every metric, values in the plotted units (metrics.json keeps SI)."""
    m = metrics.get("metrics", {})
    status = metrics.get("status", "ok")
    failure = metrics.get("failure")
    head = f"## {metrics.get('scenario', 'run')}: " + ("**FAILED**" if status != "ok" else "ran to the end")
    lines = [head, ""]
    if failure:
        lines += [f"Failed at t = {failure.get('time', float('nan')):.3f} s: {failure.get('cause', '')}", ""]
    verdicts = []
    track = metrics.get("track")
    if track:
        verdicts.append(f"**{track.get('standard', 'course')}: {'PASS' if track.get('passed') else 'FAIL'}** "
                        f"({len(track.get('cone_hits', []))} cones hit of {track.get('n_cones', '?')})")
    man = metrics.get("manoeuvre") or {}
    if "passed" in man and not track:
        verdicts.append(f"**{man.get('kind', 'manoeuvre')}: {'PASS' if man['passed'] else 'FAIL'}**")
    lines += verdicts + ([""] if verdicts else [])
    lines += [f"{metrics.get('vehicle', '')} · tyre {metrics.get('tyre', '')} ({metrics.get('tyre_model', '')}) · "
              f"road {metrics.get('road', '')} · seed {metrics.get('seed', '')}", ""]
    keys = [(k, what) for k, what in KEY_METRICS.get(page, KEY_METRICS["handling"]) if k in m]
    if keys:
        lines += ["| key figure | value |", "|---|---|"]
        lines += [f"| {what} | {_fmt(m[k].get('value'), m[k].get('unit', ''), k)} |" for k, what in keys]
        lines.append("")
    if events:
        lines += ["| t [s] | event |", "|---|---|"]
        lines += [f"| {e.time:.3f} | {e.text} |" for e in events[:30]]
        if len(events) > 30:
            lines.append(f"| | ... {len(events) - 30} more in the event log |")
        lines.append("")
    lines += ["| metric | value |", "|---|---|"]
    for k, v in m.items():
        if isinstance(v, Mapping) and "value" in v:
            lines.append(f"| {k} | {_fmt(v['value'], v.get('unit', ''), k)} |")
    return "\n".join(lines)


def is_intervention_flag(channel: str) -> bool:
    """A controller layer's on / off signal (per wheel or not): ``active``, ``*_active`` (a
    slip limiter, a bounded allocation) or an ABS ``phase`` (0 off, > 0 in a cycle)."""
    if not channel.startswith("ctrl.") or channel.count(".") < 2:
        return False
    base = split_wheel(channel.rsplit(".", 1)[-1])[0]
    return base in ("active", "phase") or base.endswith("_active")


def run_events(ch: Mapping[str, np.ndarray], metrics: Mapping, faults: Sequence[tuple[float, int, float]] = ()) -> list[Event]:
    """The events of a run, by time: motor faults ((time [s], wheel index, eta)), cone hits
    (metrics ``track.cone_hits``), controller interventions (rising and falling edges of every
    flag :func:`is_intervention_flag` names) and the failure."""
    t = ch["t"]

    def where(time: float) -> tuple[float, float] | None:
        if "x" not in ch or t.size == 0:
            return None
        k = min(int(np.searchsorted(t, time)), t.size - 1)
        return float(ch["x"][k]), float(ch["y"][k])

    events = [Event(ft, "fault", f"motor_{WHEELS[w]}", f"fault eta {eta:g}",
                    f"motor {WHEELS[w]} fault: eta = {eta:g}", where(ft)) for ft, w, eta in faults]
    hits = (metrics.get("track") or {}).get("cone_hits", [])
    for k, h in enumerate(sorted(hits, key=lambda h: h["t"])):
        events.append(Event(h["t"], "cone", "cones", f"{k + 1} hit", f"cone {h['cone']} hit (gate {h.get('section')})",
                            (h["x"], h["y"])))
    for name in sorted(c for c in ch if is_intervention_flag(c)):
        on = np.asarray(ch[name]) > 0.5
        edges = np.flatnonzero(np.diff(on.astype(np.int8)))
        for k in edges:
            state = "on" if on[k + 1] else "off"
            events.append(Event(float(t[k + 1]), "intervention", name.removeprefix("ctrl."), state,
                                f"{name.removeprefix('ctrl.')} {state}", where(float(t[k + 1]))))
    failure = metrics.get("failure")
    if failure:
        ft = float(failure.get("time", t[-1] if t.size else 0.0))
        events.append(Event(ft, "failure", "run", "failed", f"run failed: {failure.get('cause', '')}", where(ft)))
    return sorted(events, key=lambda e: e.time)


def log_metrics_panel(rec: rr.RecordingStream, markdown: str) -> None:
    rec.log(METRICS_ENTITY, rr.TextDocument(markdown, media_type="text/markdown"), static=True, strict=True)


def log_events(rec: rr.RecordingStream, events: Sequence[Event], t0: float, ground_z: float = 0.0) -> None:
    """Each lane's states on the state timeline (``events/<lane>``, from its initial state at
    ``t0``), every event in the text log, and a labelled marker in 3D from its time on."""
    initial = {"fault": "healthy", "cone": "none hit", "intervention": "off", "failure": "running"}
    lanes: dict[str, list[Event]] = {}
    for e in events:
        lanes.setdefault(e.lane, []).append(e)
    for lane, evs in lanes.items():
        times = np.array([t0] + [e.time for e in evs])
        states = [initial.get(evs[0].kind, "")] + [e.state for e in evs]
        rec.send_columns(f"{EVENTS_ROOT}/{rr.escape_entity_path_part(lane)}", indexes=[time_column(times)],
                         columns=rr.StateChange.columns(state=states), strict=True)
    if events:
        level = {"failure": "ERROR", "fault": "WARN", "cone": "WARN", "intervention": "INFO"}
        rec.send_columns(EVENT_LOG, indexes=[time_column(np.array([e.time for e in events]))],
                         columns=rr.TextLog.columns(text=[e.text for e in events],
                                                    level=[level[e.kind] for e in events]), strict=True)
    placed = [e for e in events if e.xy is not None and e.kind != "cone"]   # hit cones are marked by the course
    rec.log(EVENT_MARKERS, rr.Points3D.from_fields(radii=-5.0, colors=(255, 60, 200), show_labels=True), static=True,
            strict=True)
    times = np.array([t0] + [e.time for e in placed])
    pos = [np.zeros((0, 3))] + [np.array([[*e.xy, ground_z + 2.2] for e in placed[: k + 1]]) for k in range(len(placed))]
    labels = [lab for k in range(len(placed)) for lab in [f"{e.text} @ {e.time:.2f} s" for e in placed[: k + 1]]]
    rec.send_columns(EVENT_MARKERS, indexes=[time_column(times)],
                     columns=rr.Points3D.columns(positions=np.concatenate(pos), labels=labels).partition(
                         [len(p) for p in pos]), strict=True)
