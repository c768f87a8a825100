"""run.rrd as a manoeuvre review: a real run through ``vehsim.run(..., out=...)``, read back with
the Rerun SDK (0.41, ``rerun.chunk.RrdReader``): entities, their values, and the blueprint.

The run: ISO 3888-1 double lane change (cones, reference path), shortened to 3 s with the
course moved to x0 = 5 m so the first lane change happens, with the test estimator
``plugins_for_tests:MuGuess`` (known mu_<w> estimates) and a fixed seed 000 eq 32 band.
"""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

import vehsim
from conftest import SCENARIOS
from test_rerun_log import CAR, blueprint_tabs, blueprint_views, column, read_rrd, static_value
from vehsim.metrics import PhasePlaneBand, PhasePlaneTable
from vehsim.output import decimation_step
from vehsim.rerun_log import PhaseFrame, phase_frame, write_rrd

WHEELS = ("fl", "fr", "rl", "rr")
BAND = PhasePlaneBand(2.0, -0.02, 0.02)  # A [1/s], B1, B2 [rad/s]: narrow, so the run leaves it


@pytest.fixture(scope="module")
def review(tmp_path_factory):
    out = tmp_path_factory.mktemp("review")
    sc = vehsim.load_scenario(SCENARIOS / "iso3888_1.toml", duration=3.0,
                              **{"track.x0": 5.0, "estimator.name": "plugins_for_tests:MuGuess"})
    res = vehsim.run(sc, out, stability_band=BAND)
    assert res.ok
    step = decimation_step(res["t"], sc.file.output.rrd_rate_hz)
    return res, step, read_rrd(out / "run.rrd")


def test_review_entities(review):
    res, _, (_, data, _) = review
    expected = ["/world/car", "/world/car/body", "/world/road/patch_0", "/world/course/cones",
                "/world/course/cone_markers", "/world/course/lanes", "/world/course/hit", "/world/trajectory",
                "/world/extra_paths/reference_path", "/world/cameras/chase", "/world/cameras/top",
                "/world/cameras/overview", "/plots/yaw_rate", "/plots/beta", "/plots/beta_rate", "/plots/ay",
                "/plots/steering_wheel", "/plots/mu_road", "/plots/slip_ratio", "/plots/tyre_fx",
                "/phase_plane/axes", "/phase_plane/trajectory", "/phase_plane/state", "/phase_plane/band",
                "/review/metrics"]
    expected += [f"/estimates/mu_road_{w}" for w in WHEELS] + [f"/plots/torque/{w}" for w in WHEELS]
    missing = [e for e in expected if e not in data]
    assert not missing, missing
    cones = static_value(data["/world/course/cones"], "InstancePoses3D:translations")
    assert len(cones) == len(res.scenario.track().cones) > 10
    lanes = static_value(data["/world/course/lanes"], "LineStrips3D:strips")
    assert len(lanes) == 2 * len(res.scenario.track_layout().gates)      # both lane lines of every gate


def test_plotted_in_engineering_units(review):
    """The plots hold deg/s, g, deg, km/h (the legends name the series, the views the unit); the
    Parquet stays SI."""
    res, step, (_, data, bp) = review
    _, r = column(data["/plots/yaw_rate"], "Scalars:scalars", 2)
    np.testing.assert_allclose(r[:, 0], np.degrees(res["yaw_rate"][::step]), rtol=1e-12)
    np.testing.assert_allclose(r[:, 1], np.degrees(res["yaw_rate_ref"][::step]), rtol=1e-12)
    assert np.max(np.abs(r[:, 1])) > 5.0   # deg/s: the lane change steers, the reference is not trivially zero
    _, ay = column(data["/plots/ay"], "Scalars:scalars")
    np.testing.assert_allclose(ay[:, 0], res["ay"][::step] / 9.80665, rtol=1e-12)
    _, v = column(data["/plots/speed"], "Scalars:scalars")
    np.testing.assert_allclose(v[:, 0], 3.6 * res["speed"][::step], rtol=1e-12)
    assert static_value(data["/plots/yaw_rate"], "SeriesLines:names") == ["measured", "reference (seed 000 eqs 29-31)"]
    views = blueprint_views(bp)
    for name in ("Yaw rate [deg/s]", "Lateral acceleration [g]", "Sideslip angle [deg]", "Speed [km/h]",
                 "Steering-wheel angle [deg]", "Slip ratio [%]", "Tyre Fz [kN]", "Suspension travel [mm]"):
        assert views[name]["class"] == "TimeSeries", name
    assert (views["Yaw rate [deg/s]"]["origin"], views["Yaw rate [deg/s]"]["contents"]) == ("/plots/yaw_rate",
                                                                                          ["$origin/**"])
    np.testing.assert_array_equal(pq.read_table(res.paths["parquet"]).column("yaw_rate").to_numpy(), res["yaw_rate"])


def test_phase_plane(review):
    """State points are (beta, -scale beta_rate) in deg and deg/s of the decimated run; the
    band lines satisfy A beta + beta_dot = B1 and B2 (eq 32) once mapped back from the view."""
    res, step, (_, data, bp) = review
    beta, rate = np.degrees(res["beta"][::step]), np.degrees(res["beta_rate"][::step])
    frame = phase_frame([beta], [rate])
    _, xy = column(data["/phase_plane/state"], "Points2D:positions", 2)
    np.testing.assert_allclose(xy[:, 0], beta, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(xy[:, 1], -frame.scale * rate, rtol=1e-6, atol=1e-7)
    strips = static_value(data["/phase_plane/band"], "LineStrips2D:strips")
    assert len(strips) == 2
    for strip, b in zip(strips, (BAND.lower, BAND.upper)):
        p = np.asarray(strip)
        beta_v, beta_dot = p[:, 0], -p[:, 1] / frame.scale
        np.testing.assert_allclose(BAND.slope * beta_v + beta_dot, np.degrees(b), atol=1e-4)
    view = blueprint_views(bp)["Phase plane beta / beta_rate [deg, deg/s]"]
    assert (view["class"], view["origin"]) == ("2D", "/phase_plane")
    bounds = static_value(bp[view["entity"] + "/VisualBounds2D"], "VisualBounds2D:range")[0]
    assert bounds["x_range"][1] == pytest.approx(frame.half_x, rel=1e-6)
    assert bounds["x_range"][1] >= np.max(np.abs(beta))
    # the band is left during the lane change, and the metrics say so
    m = res.metrics["metrics"]
    assert m["phase_plane_time_outside"]["value"] > 0.0 and m["phase_plane_max_excess"]["value"] > 0.0


def test_estimate_vs_truth_views(review):
    res, step, (_, data, bp) = review
    views = blueprint_views(bp)
    for w in WHEELS:
        v = views[f"mu_road_{w}: estimates vs truth"]
        assert v["class"] == "TimeSeries" and v["origin"] == f"/estimates/mu_road_{w}"
    _, est = column(data["/estimates/mu_road_fl"], "Scalars:scalars", 2)
    np.testing.assert_array_equal(est[:, 0], res["mu_road_fl"][::step])          # truth first
    valid = est[:, 1][np.isfinite(est[:, 1])]
    assert valid[0] < 0.6 and valid[-1] > 0.99  # MuGuess: 0.5 -> 1.0 with tau 0.5 s over 3 s
    assert "Estimation" in blueprint_tabs(bp)


def test_derived_channels_in_parquet(review):
    res, _, _ = review
    out = res.paths["parquet"]
    table = pq.read_table(out)
    for name in ("yaw_rate_ref", "beta_rate"):
        np.testing.assert_array_equal(table.column(name).to_numpy(), res[name])


def test_time_varying_band_from_a_table(tmp_path):
    """A PhasePlaneTable band varies with vx: one pair of boundary lines per time sample."""
    n = 200
    t = np.arange(n) * 5e-3
    ch = {"t": t, "x": 20.0 * t, "y": np.zeros(n), "vx": np.linspace(10.0, 30.0, n),
          "beta": 0.01 * np.sin(6.0 * t), "beta_rate": 0.06 * np.cos(6.0 * t)}
    tab = PhasePlaneTable.from_function([10.0, 30.0], [0.0], [1.0], lambda v, d, mu: PhasePlaneBand(0.1 * v, -0.05, 0.05))
    a, b1, b2 = tab.lookup(ch["vx"], np.zeros(n), np.ones(n))
    path = write_rrd(tmp_path / "band.rrd", ch, CAR, phase_band=(a, b1, b2))
    _, data, _ = read_rrd(path)
    frame = phase_frame([np.degrees(ch["beta"])], [np.degrees(ch["beta_rate"])])
    assert isinstance(frame, PhaseFrame)
    rows = [s for rb in data["/phase_plane/band"] if "time" in rb.schema.names
            for s in rb.column("LineStrips2D:strips").to_pylist()]
    assert len(rows) == n
    for k in (0, n // 2, n - 1):
        lower = np.asarray(rows[k][0])
        slope = -np.diff(-lower[:, 1] / frame.scale) / np.diff(lower[:, 0])
        assert slope[0] == pytest.approx(a[k], rel=1e-5)


# ---- the viewer's cameras, page and result panel ----------------------------------------------
# The default layout at 1920 x 1080 gives the chase view 762 x 442 px (the left column's
# 2/5 of the width, the car tabs 4.7 / 10 of the height below the menu and time bars), as the
# screenshots of ../shared/tools/rerun_shots.py measure it.
CHASE_VIEW_PX = (762.0, 442.0)


def _camera(data, name):
    _, pos = column(data[f"/world/cameras/{name}"], "Transform3D:translation", 3)
    _, quat = column(data[f"/world/cameras/{name}"], "Transform3D:quaternion", 4)
    return pos, quat


def _rotate(q, v):
    """v (n, 3) rotated by quaternions q (n, 4) xyzw."""
    u, w = q[:, :3], q[:, 3:4]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def test_chase_camera_follows_the_car(review):
    """The eye moves with the car (its offset from the car stays within the chase geometry
    while the car travels ~50 m) and looks at it; the top-down eye stays above the car."""
    res, step, (_, data, bp) = review
    car_t, car = column(data["/world/car"], "Transform3D:translation", 3)
    eye, quat = _camera(data, "chase")
    assert eye.shape == car.shape
    travelled = np.linalg.norm(car[-1, :2] - car[0, :2])
    assert travelled > 40.0
    offset = np.linalg.norm(eye[:, :2] - car[:, :2], axis=1)
    length = 2.0 * res.scenario.vehicle.body.length / 2.0
    assert np.all(np.abs(offset - 2.4 * length) < 0.05 * length)          # CameraOptions.chase_distance
    fwd = _rotate(quat, np.tile([0.0, 0.0, 1.0], (len(quat), 1)))         # camera z: the view direction
    to_car = car - eye
    to_car /= np.linalg.norm(to_car, axis=1, keepdims=True)
    assert np.min(np.sum(fwd * to_car, axis=1)) > 0.99                    # the car is in the middle of the view
    top, _ = _camera(data, "top")
    np.testing.assert_allclose(top[:, :2], car[:, :2], atol=1e-4)
    views = blueprint_views(bp)
    eye_bp = static_value(bp[views["Chase camera"]["entity"] + "/EyeControls3D"], "EyeControls3D:tracking_entity")
    assert eye_bp == ["world/cameras/chase"]


def test_car_is_at_least_150_px_long_in_the_chase_view(review):
    """The body's screen box in the default chase view, every sample of the run."""
    from vehsim.rerun_log.camera import CameraOptions, CameraTrack, projected_extent
    res, step, (_, data, _) = review
    eye, quat = _camera(data, "chase")
    rot = np.stack([_rotate(quat, np.tile(e, (len(quat), 1))) for e in np.eye(3)], axis=2)
    track = CameraTrack(eye, rot, CameraOptions().fov_y)
    b = res.scenario.vehicle.body
    corners = np.array([[sx * b.length / 2, sy * b.width / 2, sz] for sx in (-1, 1) for sy in (-1, 1)
                        for sz in (-0.4, 0.8)])
    _, car = column(data["/world/car"], "Transform3D:translation", 3)
    _, cq = column(data["/world/car"], "Transform3D:quaternion", 4)
    world = np.stack([car + _rotate(cq, np.tile(c, (len(cq), 1))) for c in corners], axis=1)
    px = projected_extent(track, world, CHASE_VIEW_PX[1])
    assert np.min(px) >= 150.0, np.min(px)
    assert np.max(px) < CHASE_VIEW_PX[1]                                  # and it fits in the view


def test_overview_frames_every_cone(review):
    """Every cone and the whole trajectory project inside the overview framed for its view."""
    from vehsim.rerun_log.camera import CameraOptions, overview_camera
    res, _, (_, data, _) = review
    cones = res.scenario.track().cones
    pts = np.vstack([np.column_stack((cones, np.zeros(len(cones)))),
                     np.column_stack((res["x"], res["y"], np.zeros(res["x"].size)))])
    opts = CameraOptions()
    cam = overview_camera(pts[:, :2], opts)
    rel = pts - cam.positions[0]
    c = rel @ cam.rotations[0]
    f = 1.0 / np.tan(0.5 * opts.overview_fov_y)
    u, v = f * c[:, 0] / c[:, 2] / opts.overview_aspect, f * c[:, 1] / c[:, 2]
    assert np.all(c[:, 2] > 0) and np.max(np.abs(u)) <= 1.0 and np.max(np.abs(v)) <= 1.0
    stored = static_value(data["/world/cameras/overview"], "Transform3D:translation")
    np.testing.assert_allclose(np.ravel(stored), cam.positions[0], rtol=1e-5)   # the recording holds this pose


def _active_page(bp) -> str:
    """Display name of the active tab of the blueprint's "Plots" tabs."""
    for batches in bp.values():
        names = [rb for rb in batches if "ContainerBlueprint:display_name" in rb.schema.names]
        if names and static_value(batches, "ContainerBlueprint:display_name") == ["Plots"]:
            child = static_value(batches, "ContainerBlueprint:active_tab")[0]
            return static_value(bp["/" + child.lstrip("/")], "ContainerBlueprint:display_name")[0]
    raise KeyError("Plots")


def test_page_and_result_panel_of_a_course(review):
    res, _, (_, data, bp) = review
    assert _active_page(bp) == "Handling"
    text = static_value(data["/review/metrics"], "TextDocument:text")[0]
    track = res.metrics["track"]
    verdict = "PASS" if track["passed"] else "FAIL"
    assert f"ISO 3888-1: {verdict}" in text and f"{len(track['cone_hits'])} cones hit of {track['n_cones']}" in text
    entry = res.metrics["metrics"]["entry_speed"]["value"] * 3.6
    assert f"| entry speed | {entry:.4g} km/h |" in text                    # key figures in km/h, deg/s, g
    assert "| yaw-rate error, RMS |" in text and "deg/s |" in text


def test_braking_run_opens_on_its_page_with_events(tmp_path):
    """split-mu braking opens on the Braking page (speeds, ax, slips, torques, distance since
    braking, lateral deviation); a motor fault and the failure are events on the timeline."""
    sc = vehsim.load_scenario(SCENARIOS / "split_mu_braking.toml", duration=2.5)
    res = vehsim.run(sc, tmp_path)
    _, data, bp = read_rrd(tmp_path / "run.rrd")
    assert _active_page(bp) == "Braking"
    views = blueprint_views(bp)
    for name in ("Car and wheel speeds [km/h]", "Longitudinal acceleration [g]", "Slip ratio [%]", "Brake torque [N m]",
                 "Distance since braking [m]", "Lateral deviation from the braking heading [m]"):
        assert views[name]["class"] == "TimeSeries", name
    t_brake = res.metrics["metrics"]["t_brake"]["value"]
    t, dist = column(data["/plots/braking_distance"], "Scalars:scalars")
    assert np.all(dist[t < t_brake - 1e-9] == 0.0) and dist[-1, 0] > 5.0
    text = static_value(data["/review/metrics"], "TextDocument:text")[0]
    assert "| stopping distance |" in text or "| lateral deviation |" in text


def test_events_on_the_timeline(tmp_path):
    """Motor faults, cone hits and a failure become state changes, log lines and 3D markers."""
    from vehsim.rerun_log.report import run_events
    n = 400
    t = np.arange(n) * 0.01
    ch = {"t": t, "x": 20.0 * t, "y": np.zeros(n), "ctrl.abs.active": (t > 1.0) & (t < 2.0)}
    metrics = {"status": "failed", "failure": {"time": 3.5, "cause": "diverged"},
               "track": {"cone_hits": [{"cone": 4, "section": 2, "x": 30.0, "y": 1.0, "t": 1.5}]}}
    events = run_events(ch, metrics, faults=[(2.5, 3, 0.0)])
    assert [(e.time, e.kind) for e in events] == [(1.01, "intervention"), (1.5, "cone"), (2.0, "intervention"),
                                                  (2.5, "fault"), (3.5, "failure")]
    path = write_rrd(tmp_path / "ev.rrd", {k: np.asarray(v, dtype=float) for k, v in ch.items()}, CAR,
                     metrics=metrics, faults=[(2.5, 3, 0.0)])
    _, data, bp = read_rrd(path)
    ts, states = [], []
    for rb in data["/events/motor_rr"]:
        if "time" in rb.schema.names:
            ts += list(rb.column("time").to_numpy().astype("timedelta64[ns]").astype(np.int64) * 1e-9)
            states += [s[0] for s in rb.column("StateChange:state").to_pylist()]
    assert states == ["healthy", "fault eta 0"] and ts[1] == pytest.approx(2.5)
    log = [s[0] for rb in data["/events/log"] if "TextLog:text" in rb.schema.names
           for s in rb.column("TextLog:text").to_pylist()]
    assert log[-1] == "run failed: diverged" and "motor rr fault: eta = 0" in log
    assert "Events" in blueprint_views(bp)
    assert "**FAILED**" in static_value(data["/review/metrics"], "TextDocument:text")[0]
