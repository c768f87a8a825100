"""The recording of one run (``run.rrd``): the scene (road, course, trajectory, car, cameras),
every channel as plots in engineering units, the phase plane, the result panel, the events and
the default blueprint opened on the run's page (see :mod:`vehsim.rerun_log` for the entity tree)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import rerun as rr

from vehsim.channels import estimate_truth_pairs
from vehsim.rerun_log.camera import CameraOptions, chase_camera, overview_camera, top_camera
from vehsim.rerun_log.geometry import CarGeometry
from vehsim.rerun_log.pages import PAGES, choose_page, page_views, run_blueprint
from vehsim.rerun_log.phase import PHASE_ENTITY, log_phase_axes, log_phase_band, log_phase_run, phase_frame
from vehsim.rerun_log.report import log_events, log_metrics_panel, metrics_markdown, run_events
from vehsim.rerun_log.scene import (
    Course,
    log_camera,
    log_car_marker,
    log_car_motion,
    log_car_shapes,
    log_course,
    log_paths,
    log_road,
    log_trajectory,
)
from vehsim.rerun_log.series import (
    PlotGroup,
    Series,
    axis_and_legend,
    braking_channels,
    estimate_groups,
    group_values,
    log_group,
    plot_groups,
    wheel_ground_speeds,
)
from vehsim.rerun_log.stream import recording, time_column, validate_channels

DEG = 180.0 / math.pi


def write_rrd(
    path: str | Path,
    channels: Mapping[str, np.ndarray],
    car: CarGeometry,
    road_patches: Sequence[tuple[np.ndarray, float]] = (),
    *,
    recording_name: str = "vehsim run",
    application_id: str = "vehsim",
    extra_paths: Mapping[str, np.ndarray] = {},  # noqa: B006 - read-only default, never mutated
    course: Course | None = None,
    phase_band: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    units: Mapping[str, str] | None = None,
    metrics: Mapping | None = None,
    page: str = "auto",
    faults: Sequence[tuple[float, int, float]] = (),
    cameras: CameraOptions = CameraOptions(),
) -> Path:
    """Write a run to a Rerun .rrd file with its default blueprint; returns the path.

    `channels` maps name -> 1D array (SI, all the same length) and must contain `t` [s];
    missing channels are skipped (the car is drawn with zero for a missing pose). `units`: the
    units of the ECU-side channels (``RunResult.units``). `course`: cones, lane lines and hits.
    `phase_band`: seed 000 eq 32 (A [1/s], B1, B2 [rad/s]) per sample. `metrics`: the run's
    metrics.json content, for the result panel and events. `page`: the page it opens on (one
    of :data:`~vehsim.rerun_log.pages.PAGES`, or "auto": from the metrics' manoeuvre and track).
    `faults`: motor faults (time [s], wheel index, eta), as events. Uses its own
    RecordingStream, so concurrent or repeated calls in one process do not interfere.
    """
    path = Path(path)
    ch = validate_channels(channels)
    t = ch["t"]
    wheel_pos = np.asarray(car.wheel_positions, dtype=np.float64)
    if wheel_pos.shape != (4, 3):
        raise ValueError(f"car.wheel_positions must have shape (4, 3) (fl, fr, rl, rr), got {wheel_pos.shape}")
    # Validate everything before the file is opened, so bad input leaves no half-written file.
    patches = _validate_patches(road_patches)
    paths = _validate_paths(extra_paths)
    metrics = metrics or {}
    units = units or {}
    if page != "auto" and page not in PAGES:
        raise ValueError(f"page must be 'auto' or one of {', '.join(PAGES)}, got {page!r}")
    page = choose_page(page, (metrics.get("manoeuvre") or {}).get("kind", "none"),
                       (metrics.get("track") or {}).get("kind", "none"), list(ch))
    band = None if phase_band is None else tuple(np.broadcast_to(np.asarray(v, dtype=np.float64), t.shape)
                                                 for v in phase_band)

    groups = plot_groups(ch, units)
    est, extra = estimate_groups(ch, estimate_truth_pairs(ch), units)
    view_ch = ch | wheel_ground_speeds(ch) | extra
    braking = []
    t_brake = (metrics.get("metrics") or {}).get("t_brake", {}).get("value")
    if page == "braking" and t_brake is not None and "x" in ch and "y" in ch:
        view_ch |= braking_channels(ch, float(t_brake))
        braking = [PlotGroup("plots/braking_distance", "Distance since braking", "m", 1.0,
                             (Series("review.braking_distance", "distance", (230, 230, 230)),)),
                   PlotGroup("plots/lateral_deviation", "Lateral deviation from the braking heading", "m", 1.0,
                             (Series("review.lateral_deviation", "lateral", (230, 230, 230)),))]
    all_groups = groups + est + braking
    values = {g.entity: group_values(g, view_ch) for g in all_groups}
    axes = {g.entity: (*axis_and_legend(values[g.entity]), len(g.series)) for g in all_groups}
    frame = None
    if "beta" in ch and "beta_rate" in ch:
        frame = phase_frame([ch["beta"] * DEG], [ch["beta_rate"] * DEG])
    events = run_events(ch, metrics, faults)
    pages = page_views({g.entity: g.view_name for g in groups + est}, axes, phase=frame,
                       estimates=[(g.entity, g.view_name) for g in est if not g.entity.startswith("estimates/prob")],
                       braking=[(g.entity, g.view_name) for g in braking])
    blueprint = run_blueprint(pages, page, has_events=bool(events))

    path.parent.mkdir(parents=True, exist_ok=True)
    with recording(path, blueprint, application_id, recording_name) as rec:
        time_col = time_column(t)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, strict=True)
        log_road(rec, patches)
        ground = _ground(ch, car)
        if "x" in ch and "y" in ch:
            log_trajectory(rec, ch, ground)
            _log_cameras(rec, time_col, ch, car, ground, course, cameras)
            log_car_marker(rec, time_col, ch, ground)
        log_paths(rec, paths)
        if course is not None and len(course.cones):
            log_course(rec, course, float(t[0]))
        log_car_shapes(rec, car)
        log_car_motion(rec, time_col, ch, car)
        for g in all_groups:
            log_group(rec, g, time_col, view_ch, values[g.entity])
        if frame is not None:
            log_phase_axes(rec, PHASE_ENTITY, frame, units=("deg", "deg/s"))
            log_phase_run(rec, PHASE_ENTITY, time_col, frame, ch["beta"] * DEG, ch["beta_rate"] * DEG,
                          line=(150, 150, 150), points=(230, 40, 40))
            if band is not None:
                a, b1, b2 = band
                log_phase_band(rec, f"{PHASE_ENTITY}/band", time_col, frame, (a, b1 * DEG, b2 * DEG))
        log_metrics_panel(rec, metrics_markdown(metrics, page, events) if metrics else "## run\n\nno metrics")
        ground_z = float(np.median(ground)) if ground.size else 0.0
        log_events(rec, events, float(t[0]), ground_z)
    return path


def _ground(ch: Mapping[str, np.ndarray], car: CarGeometry) -> np.ndarray:
    """Road height under the CG [m]: the CG height minus its static height above the road."""
    z = ch.get("z")
    if z is None:
        return np.zeros_like(ch["t"])
    return z + float(np.mean(np.asarray(car.wheel_positions)[:, 2])) - car.wheel_radius


def _log_cameras(rec, time_col, ch, car: CarGeometry, ground, course: Course | None, opts: CameraOptions) -> None:
    """The chase and top-down cameras along the run and the overview over the whole course."""
    length = 2.0 * car.body_half_size[0]
    yaw = ch.get("yaw", np.zeros_like(ch["t"]))
    log_camera(rec, "chase", time_col, chase_camera(ch["t"], ch["x"], ch["y"], ground, yaw, length, opts))
    log_camera(rec, "top", time_col, top_camera(ch["x"], ch["y"], ground, length, opts))
    pts = [np.column_stack((ch["x"], ch["y"]))]
    if course is not None and len(course.cones):
        pts.append(course.cones)
    log_camera(rec, "overview", None, overview_camera(np.concatenate(pts), opts))


def _validate_patches(road_patches: Sequence[tuple[np.ndarray, float]]) -> list[tuple[np.ndarray, float]]:
    out = []
    for i, (poly, mu) in enumerate(road_patches):
        poly = np.asarray(poly, dtype=np.float64)
        if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
            raise ValueError(f"road patch {i}: polygon must have shape (N>=3, 2) world xy [m], got {poly.shape}")
        if np.allclose(poly[0], poly[-1]):
            poly = poly[:-1]  # closed ring given: drop the repeated vertex
        if poly.shape[0] < 3 or not np.isfinite(poly).all() or not np.isfinite(mu):
            raise ValueError(f"road patch {i}: polygon needs >= 3 distinct finite vertices and a finite mu, got mu={mu!r}")
        out.append((poly, float(mu)))
    return out


def _validate_paths(extra_paths: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {}
    for name, pts in extra_paths.items():
        pts = np.asarray(pts, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] not in (2, 3):
            raise ValueError(f"extra path {name!r} must have shape (N, 2) or (N, 3) [m], got {pts.shape}")
        if pts.shape[1] == 2:
            pts = np.column_stack((pts, np.zeros(pts.shape[0])))  # planar path drawn on the road plane
        out[name] = pts
    return out
