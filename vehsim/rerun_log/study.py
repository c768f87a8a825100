"""The recording of a study (``study.rrd``): several runs side by side on one road and course,
each under ``runs/<label>/`` (its plotted channels, trajectory and car in the run's colour,
phase-plane trajectory), with a blueprint that overlays them: every car on the road seen from a
course overview and from a camera following the first run, one plot per key channel with every
run (and its reference where the channel has one), and the phase planes."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from vehsim.channels import display_unit
from vehsim.rerun_log.camera import CameraOptions, chase_camera, overview_camera
from vehsim.rerun_log.geometry import WHEELS, CarGeometry, quat_zyx
from vehsim.rerun_log.pages import camera_view, with_panels
from vehsim.rerun_log.phase import PHASE_ENTITY, PhaseFrame, log_phase_axes, log_phase_run, phase_frame, phase_view
from vehsim.rerun_log.scene import Course, log_camera, log_car_marker, log_car_shapes, log_course, log_road, log_trajectory
from vehsim.rerun_log.series import PlotGroup, Series, axis_and_legend, group_values, log_group
from vehsim.rerun_log.stream import entity_part, recording, time_column, validate_channels

# Run colours of a study (qualitative palette, distinct on the dark viewer background).
RUN_COLOURS = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207), (127, 127, 127),
)
def _unit(channel: str) -> tuple[str, float]:
    """Plotted unit and factor: the contract's, or the driver demand's (``DriverDemand.UNITS``)."""
    from vehsim.ecu_api import DriverDemand
    driver = {f"driver.{n}": u for n, u in zip(DriverDemand.CHANNELS, DriverDemand.UNITS)}
    return display_unit(channel, driver.get(channel))


# channel -> its reference, drawn in the same plot in the run's colour, dimmed
REFERENCES = {"yaw_rate": "yaw_rate_ref"}
DEG = 180.0 / math.pi
DEFAULT_CAR = CarGeometry(body_half_size=(2.25, 0.9, 0.5), body_center=(0.0, 0.0, 0.0),
                          wheel_positions=np.array([[1.3, 0.78, -0.24], [1.3, -0.78, -0.24], [-1.4, 0.78, -0.24],
                                                    [-1.4, -0.78, -0.24]]), wheel_radius=0.31, wheel_width=0.21)


def write_study_recording(
    path: str | Path,
    runs: Sequence[tuple[str, Mapping[str, np.ndarray]]],
    overlay: Sequence[tuple[str, str]],
    *,
    car: CarGeometry = DEFAULT_CAR,
    road_patches: Sequence[tuple[np.ndarray, float]] = (),
    course: Course | None = None,
    recording_name: str = "vehsim study",
    application_id: str = "vehsim",
) -> Path:
    """Write several runs into one .rrd, each under ``runs/<label>/``, overlaid by the blueprint.

    `runs`: (label, channels) with labels unique; channels SI as for :func:`write_rrd` (each
    run has its own `t` [s]; all share the `time` timeline from their start). `overlay`:
    (channel, view title) plotted for every run in one view each, in engineering units, with
    the channel's reference (:data:`REFERENCES`) where the run has it. `car`: the drawn car;
    `road_patches` and `course`: the road and cone course the runs share (the first run's).
    """
    path = Path(path)
    labels = [label for label, _ in runs]
    if len(set(labels)) != len(labels):
        raise ValueError(f"study run labels must be unique, got {labels}")
    chans = [validate_channels(ch) for _, ch in runs]
    parts = {label: f"runs/{entity_part(label)}" for label in labels}
    colours = {label: RUN_COLOURS[i % len(RUN_COLOURS)] for i, label in enumerate(labels)}
    phased = [(label, ch) for label, ch in zip(labels, chans) if "beta" in ch and "beta_rate" in ch]
    frame = phase_frame([c["beta"] * DEG for _, c in phased], [c["beta_rate"] * DEG for _, c in phased]) if phased else None
    placed = [(label, ch) for label, ch in zip(labels, chans) if "x" in ch and "y" in ch]
    groups = {label: _run_groups(parts[label], label, ch, overlay, colours[label]) for label, ch in zip(labels, chans)}

    views: list[rrb.View] = []
    for channel, title in overlay:
        mine = [g for label in labels for g in groups[label] if g.title == channel]
        if not mine:
            continue
        unit = _unit(channel)[0]
        values = np.concatenate([group_values(g, c).ravel() for label, c in zip(labels, chans)
                                 for g in groups[label] if g.title == channel])
        with_ref = any(len(g.series) > 1 for g in mine)
        # one legend row per run above the data; the yaw rate's references (dimmed, same colours)
        # would double the rows, so that view shows no legend (the others name the colours)
        y_range, corner = axis_and_legend(np.tile(values[:, None], (1, 1 if with_ref else len(mine))),
                                          max_lines=10)     # three rows of plots: ~220 px each
        name = f"{title} [{unit}]" if unit not in ("", "-") else title
        views.append(rrb.TimeSeriesView(origin="/", contents=[f"+ /{g.entity}" for g in mine], name=name,
                                        axis_y=rrb.ScalarAxis(range=y_range),
                                        plot_legend=rrb.PlotLegend(corner, visible=not with_ref)))
    left: list[rrb.View | rrb.Container] = []
    if placed:
        roots = ["world"] + [f"{parts[label]}/world" for label, _ in placed]
        hide = [f"{parts[label]}/world/car_marker" for label, _ in placed]
        left.append(rrb.Tabs(camera_view("Course overview", "overview", roots=roots),
                             camera_view(f"Following {placed[0][0]}", "chase", hide, roots), name="Cars"))
    if frame is not None:
        left.append(phase_view(frame, "/", [f"+ /{PHASE_ENTITY}/**"] + [f"+ /{parts[label]}/{PHASE_ENTITY}/**"
                                                                       for label, _ in phased]))
    main = rrb.Horizontal(rrb.Vertical(*left), rrb.Grid(*views, name="Overlays", grid_columns=2), column_shares=[2, 3],
                          name="Overview") if views and left else (rrb.Vertical(*left) if left else rrb.Grid(*views))
    root = main
    if frame is not None and len(phased) > 1:
        # the phase planes side by side too, one per run on the same axes (the overlay hides
        # a small trajectory under a large one)
        side = [phase_view(frame, "/", [f"+ /{PHASE_ENTITY}/**", f"+ /{parts[label]}/{PHASE_ENTITY}/**"], name=label)
                for label, _ in phased]
        root = rrb.Tabs(main, rrb.Grid(*side, name="Phase planes side by side"))
    path.parent.mkdir(parents=True, exist_ok=True)
    with recording(path, with_panels(root), application_id, recording_name) as rec:
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, strict=True)
        log_road(rec, road_patches)
        if course is not None and len(course.cones):
            log_course(rec, Course(course.cones, course.cone_radius, course.lanes), 0.0)
        if frame is not None:
            log_phase_axes(rec, PHASE_ENTITY, frame, units=("deg", "deg/s"))
        for label, ch in zip(labels, chans):
            _log_study_run(rec, parts[label], ch, groups[label], colours[label], car, frame)
        if placed:
            label_at = _log_labels(rec, [(label, ch) for label, ch in placed], parts, colours)
            first = placed[0][1]
            length = 2.0 * car.body_half_size[0]
            log_camera(rec, "chase", time_column(first["t"]),
                       chase_camera(first["t"], first["x"], first["y"], np.zeros_like(first["x"]),
                                    first.get("yaw", np.zeros_like(first["x"])), length, CameraOptions()))
            pts = [np.column_stack((c["x"], c["y"])) for _, c in placed] + [label_at] + (
                [course.cones] if course is not None and len(course.cones) else [])
            # the study's overview is the large 3D view, about 1.7 : 1
            log_camera(rec, "overview", None, overview_camera(np.concatenate(pts), CameraOptions(overview_aspect=1.6)))
    return path


def _run_groups(root: str, label: str, ch: Mapping[str, np.ndarray], overlay: Sequence[tuple[str, str]],
                colour) -> list[PlotGroup]:
    """One plot group per overlaid channel of one run (``title`` = the channel, matched by the view)."""
    out = []
    for channel, _ in overlay:
        if channel not in ch:
            continue
        unit, factor = _unit(channel)
        series = [Series(channel, label, colour)]
        ref = REFERENCES.get(channel)
        if ref in ch:
            series.append(Series(ref, f"{label} reference", tuple(int(0.6 * c) for c in colour)))
        out.append(PlotGroup(f"{root}/plots/{entity_part(channel)}", channel, unit, factor, tuple(series)))
    return out


def _log_study_run(rec: rr.RecordingStream, root: str, ch: Mapping[str, np.ndarray], groups: Sequence[PlotGroup],
                   colour, car: CarGeometry, frame: PhaseFrame | None) -> None:
    """One run: its plots, trajectory, car (body in the run's colour) and phase-plane trajectory."""
    time_col = time_column(ch["t"])
    for g in groups:
        log_group(rec, g, time_col, ch)
    if "x" in ch and "y" in ch:
        zeros = np.zeros_like(ch["x"])
        log_trajectory(rec, ch, zeros, entity=f"{root}/world/trajectory", colour=colour)
        z = ch.get("z", zeros)
        rec.send_columns(f"{root}/world/car", indexes=[time_col], columns=rr.Transform3D.columns(
            translation=np.column_stack((ch["x"], ch["y"], z)),
            quaternion=quat_zyx(*(ch.get(k, zeros) for k in ("roll", "pitch", "yaw")))), strict=True)
        log_car_shapes(rec, car, root=f"{root}/world/car", colour=colour)
        for i, w in enumerate(WHEELS):
            rec.log(f"{root}/world/car/wheel_{w}", rr.Transform3D(translation=car.wheel_positions[i]), static=True,
                    strict=True)
        log_car_marker(rec, time_col, ch, zeros, entity=f"{root}/world/car_marker", colour=colour)
    if frame is not None and "beta" in ch and "beta_rate" in ch:
        log_phase_run(rec, f"{root}/{PHASE_ENTITY}", time_col, frame, ch["beta"] * DEG, ch["beta_rate"] * DEG,
                      line=colour, points=colour)


def spread_labels(ends: np.ndarray, min_gap: float) -> np.ndarray:
    """Label positions (k, 2) near the trajectories' end points ``ends`` (k, 2) [m], moved
    apart in y so that no two are closer than ``min_gap`` [m] (sorted greedy sweep)."""
    pos = np.array(ends, dtype=float)
    order = np.argsort(pos[:, 1], kind="stable")
    for k, b in enumerate(order):
        near = [a for a in order[:k] if abs(pos[b, 0] - pos[a, 0]) < 8 * min_gap]   # a label's width
        if near:
            pos[b, 1] = max(pos[b, 1], max(pos[a, 1] for a in near) + min_gap)
    return pos


def _log_labels(rec: rr.RecordingStream, placed, parts, colours) -> np.ndarray:
    """Each run's name at the end of its trajectory, spread so they do not overlap, with a
    leader line; returns the points the overview must frame so that no name is cut (each
    name's anchor and about half a name's width either side of it) [m]."""
    ends = np.array([[c["x"][-1], c["y"][-1]] for _, c in placed])
    extent = float(max(np.ptp(np.concatenate([c["x"] for _, c in placed])),
                       np.ptp(np.concatenate([c["y"] for _, c in placed])), 20.0))
    at = spread_labels(ends + [0.0, 0.02 * extent], 0.03 * extent)
    for (label, _), end, pos in zip(placed, ends, at):
        root = parts[label]
        rec.log(f"{root}/world/label", rr.Points3D([[*pos, 0.05]], radii=-2.0, colors=colours[label], labels=label,
                                                   show_labels=True), static=True, strict=True)
        rec.log(f"{root}/world/label/leader", rr.LineStrips3D([[[*end, 0.05], [*pos, 0.05]]], colors=colours[label],
                                                              radii=-0.75), static=True, strict=True)
    half = 0.09 * extent   # about half a label of ~16 characters at the overview's scale
    return np.vstack((at - [half, 0.0], at + [half, 0.0]))
