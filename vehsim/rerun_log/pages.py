"""The review's layout: which page a run opens on (chosen from the kind of test), and the
default blueprint: the chase / top-down camera, the course overview and the result panel on
the left; the pages of plots and the event timeline on the right.

Pages: handling (yaw rate with reference, ay, beta, steering input, roll, phase plane),
braking (speeds, ax, slips, brake and motor torques, distance since braking, lateral
deviation, yaw rate), traction (wheel vs car speed, slips, torques, ax, mu), estimation
(estimate vs truth with +-1 sigma, model probabilities), controllers (each layer's signals by
unit, compute times), and the general ones (vehicle motion, wheels, tyre forces, torques, ECU).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import rerun.blueprint as rrb

from vehsim.rerun_log.camera import CAMERA_ROOT
from vehsim.rerun_log.phase import PhaseFrame, phase_view
from vehsim.rerun_log.report import EVENT_LOG, EVENTS_ROOT, METRICS_ENTITY
from vehsim.rerun_log.stream import TIMELINE

PAGES = ("handling", "braking", "traction", "estimation", "controllers")
PAGE_TITLES = {"handling": "Handling", "braking": "Braking", "traction": "Traction", "estimation": "Estimation",
               "controllers": "Controllers"}
HANDLING_MANOEUVRES = ("step_steer", "sine_with_dwell", "lane_change", "steady_state_circular")


def choose_page(requested: str, manoeuvre: str, track: str, channels: Sequence[str]) -> str:
    """The page a run opens on: ``requested`` unless "auto"; else by the test: braking and
    launch manoeuvres -> braking, traction; steering tests and cone courses -> handling; a run
    with estimators and no controller layer -> estimation; with controller layers -> controllers;
    otherwise from the driver: braking when it brakes, traction when it drives off, else handling."""
    if requested != "auto":
        return requested
    if manoeuvre == "braking":
        return "braking"
    if manoeuvre == "launch":
        return "traction"
    if manoeuvre in HANDLING_MANOEUVRES or track != "none":
        return "handling"
    names = set(channels)
    layers = {c.split(".")[1] for c in names if c.startswith("ctrl.") and c.count(".") >= 2}
    if any(c.startswith("est.") for c in names) and not layers:
        return "estimation"
    if layers:
        return "controllers"
    return "handling"


def _ts(entities: Sequence[str], name: str, axes: Mapping[str, tuple]) -> rrb.TimeSeriesView:
    """A time-series view of ``entities``; its y range and legend corner from the first one's
    data (``axes``: entity -> (y range, legend corner, series count))."""
    y_range, corner, k = axes.get(entities[0], (None, rrb.Corner2D.LeftTop, 1))
    k = sum(axes.get(e, (None, None, 1))[2] for e in entities)
    # one entity: the view's origin (half the blueprint's cost of a contents list)
    where = {"origin": entities[0]} if len(entities) == 1 else {"origin": "/", "contents": [f"+ /{e}" for e in entities]}
    return rrb.TimeSeriesView(**where, name=name,
                              axis_y=rrb.ScalarAxis(range=y_range) if y_range is not None and len(entities) == 1 else None,
                              plot_legend=rrb.PlotLegend(corner, visible=k > 1))


def _grid(name: str, views: list):
    """A page of plots: one column of full-width plots (the viewer labels the time axis every
    second only on plots wider than ~60 px per second of the run), two columns above five."""
    if not views:
        return None
    return rrb.Vertical(*views, name=name) if len(views) <= 5 else rrb.Grid(*views, name=name, grid_columns=2)


def page_views(groups: Mapping[str, str], axes: Mapping[str, tuple], *, phase: PhaseFrame | None,
               estimates: Sequence[tuple[str, str]], braking: Sequence[tuple[str, str]]) -> dict[str, object]:
    """Every page (name -> Grid) of the plots present. ``groups``: entity -> view name;
    ``estimates``: (entity, view name) of estimate-vs-truth plots; ``braking``: the braking
    page's derived plots (distance since braking, lateral deviation)."""
    def under(prefix: str) -> list[str]:
        return [e for e in groups if e == prefix or e.startswith(prefix + "/")]

    def v(*entities: str, name: str | None = None):
        # a group split by unit (ECU channels of two units) is its sub-entities, one plot
        present = [x for e in entities for x in ([e] if e in groups else under(e))]
        return _ts(present, name or groups[present[0]], axes) if present else None

    def keep(views):
        return [x for x in views if x is not None]

    handling = _grid("Handling", keep([v("plots/yaw_rate"), v("plots/ay"), v("plots/beta"), v("plots/steering_wheel"),
                                       v("plots/roll_pitch")]))
    if phase is not None:    # the phase plane beside the time plots, square-ish
        handling = rrb.Horizontal(*([handling] if handling else []), phase_view(phase), name="Handling",
                                  column_shares=[3, 2] if handling else None)
    derived = [_ts([e], name, axes) for e, name in braking]
    pages = {
        "handling": handling,
        "braking": _grid("Braking", keep([v("plots/wheel_ground_speed", name="Car and wheel speeds [km/h]") or v("plots/speed"),
                                          v("plots/ax"), v("plots/slip_ratio"), v("plots/torque_brake"),
                                          v("plots/torque_motor"), v("plots/yaw_rate")] + derived
                                         + [v("plots/steering_wheel")])),
        "traction": _grid("Traction", keep([v("plots/wheel_ground_speed", name="Car and wheel speeds [km/h]"),
                                            v("plots/slip_ratio"), v("plots/torque_cmd"), v("plots/torque_motor"),
                                            v("plots/ax"), v("plots/mu_road")])),
        "estimation": _grid("Estimation", [_ts([e], name, axes) for e, name in estimates]
                            + keep([v(e) for e in under("estimates/probabilities")])),
        "controllers": _grid("Controllers", keep([v(e) for e in under("ctrl")] + [v(e) for e in under("est")]
                                                 + [v(e) for e in under("ecu")])),
    }
    pages |= {
        "motion": _grid("Vehicle motion", keep([v("plots/speed"), v("plots/vx"), v("plots/vy_vz"), v("plots/ax"),
                                                v("plots/roll_pitch"), v("plots/body_rates"), v("plots/beta_rate"), v("plots/yaw"),
                                                v("plots/heading_rate"), v("plots/a_ground"),
                                                v("plots/y"), v("plots/x"), v("plots/z")])),
        "wheels": _grid("Wheels", keep([v("plots/wheel_ground_speed", name="Car and wheel speeds [km/h]"),
                                        v("plots/wheel_speed"), v("plots/slip_ratio"), v("plots/slip_angle"),
                                        v("plots/steer"), v("plots/susp_travel"), v("plots/mu_road"), v("plots/camber"),
                                        v("plots/rolling_radius")])),
        "forces": _grid("Tyre forces", keep([v("plots/tyre_fx"), v("plots/tyre_fy"), v("plots/tyre_fz"),
                                             v("plots/axle_fy"), v("plots/tyre_mz"), v("plots/tyre_mx"),
                                             v("plots/tyre_my")])),
        "torques": _grid("Torques", keep([v(f"plots/torque/{w}") for w in ("fl", "fr", "rl", "rr")]
                                         + [v("plots/torque_motor"), v("plots/torque_brake"), v("plots/brake_pressure")])),
        "ecu": _grid("ECU channels", keep([v(e) for e in under("sensor") + under("driver") + under("cmd")
                                           + under("plots/other")] + [v("plots/imu_f"), v("plots/imu_w")])),
    }
    return {k: g for k, g in pages.items() if g is not None}


def camera_view(name: str, camera: str, extra_hidden: Sequence[str] = (), roots: Sequence[str] = ("world",)) -> rrb.Spatial3DView:
    """A 3D view of everything under ``roots`` whose eye is the camera entity ``camera``."""
    contents = ([f"+ /{r}/**" for r in roots] + [f"- /{CAMERA_ROOT}/**", f"+ /{CAMERA_ROOT}/{camera}"]
                + [f"- /{e}" for e in extra_hidden])
    return rrb.Spatial3DView(origin="/", contents=contents, name=name, line_grid=rrb.LineGrid3D(visible=False),
                             eye_controls=rrb.EyeControls3D(tracking_entity=f"{CAMERA_ROOT}/{camera}"))


def run_blueprint(pages: Mapping[str, object], page: str, *, has_events: bool) -> rrb.Blueprint:
    """Left: chase and top-down cameras, the course overview, the result and event log; right:
    the pages (``page`` open) over the event timeline."""
    # the test pages other than the run's own are of no use to it (a braking page for a step steer)
    order = [page] + [p for p in ("handling", "estimation", "controllers") if p != page] + [
        "motion", "wheels", "forces", "torques", "ecu"]
    tabs = [pages[p] for p in order if p in pages]
    chase = camera_view("Chase camera", "chase", ["world/car_marker"])
    top = camera_view("Top-down camera", "top", ["world/car_marker"])
    overview = camera_view("Course overview", "overview")
    result = rrb.TextDocumentView(origin=METRICS_ENTITY, name="Result")
    if has_events:
        kind = rrb.encodings.TextLogColumnKind
        columns = rrb.TextLogColumns(text_log_columns=[rrb.encodings.TextLogColumn(kind.EntityPath, visible=False),
                                                       rrb.encodings.TextLogColumn(kind.LogLevel),
                                                       rrb.encodings.TextLogColumn(kind.Body)])
        result = rrb.Tabs(result, rrb.TextLogView(origin=EVENT_LOG, name="Event log", columns=columns))
    left = rrb.Vertical(rrb.Tabs(chase, top, name="Car"), overview, result, row_shares=[4.7, 2.5, 2.8])
    right: object = rrb.Tabs(*tabs, name="Plots", active_tab=0) if tabs else None
    if right is not None and has_events:
        right = rrb.Vertical(right, rrb.StateTimelineView(origin=EVENTS_ROOT, contents=[f"+ /{EVENTS_ROOT}/**",
                                                                                          f"- /{EVENT_LOG}"],
                                                          name="Events"), row_shares=[8.6, 1.4])
    root = rrb.Horizontal(left, right, column_shares=[2, 3]) if right is not None else left
    return with_panels(root)


def with_panels(root) -> rrb.Blueprint:
    """The blueprint of ``root``: only our views, the side panels closed, the time controls shown."""
    return rrb.Blueprint(root, rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
                         rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
                         auto_views=False, auto_layout=False)
