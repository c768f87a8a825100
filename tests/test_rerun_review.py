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
    expected = ["/world/car", "/world/car/body", "/world/road/patch_0", "/world/cones", "/world/trajectory",
                "/world/extra_paths/reference_path", "/plots/yaw_rate", "/plots/yaw_rate/reference",
                "/plots/sideslip", "/plots/sideslip_rate", "/plots/lateral_acceleration",
                "/phase_plane/axes", "/phase_plane/trajectory", "/phase_plane/state", "/phase_plane/band"]
    for w in WHEELS:
        expected += [f"/est/mu_guess/mu_{w}", f"/plots/mu_road/{w}", f"/plots/slip_ratio/{w}", f"/plots/slip_angle/{w}",
                     f"/plots/tyre_fx/{w}", f"/plots/tyre_fy/{w}", f"/plots/torque/{w}/motor", f"/plots/torque/{w}/brake"]
    missing = [e for e in expected if e not in data]
    assert not missing, missing
    cones = static_value(data["/world/cones"], "Points3D:positions")
    assert len(cones) == len(res.scenario.track().cones) > 10


def test_yaw_rate_and_reference_share_a_view(review):
    res, step, (_, data, bp) = review
    _, r = column(data["/plots/yaw_rate"], "Scalars:scalars")
    _, ref = column(data["/plots/yaw_rate/reference"], "Scalars:scalars")
    np.testing.assert_array_equal(r[:, 0], res["yaw_rate"][::step])
    np.testing.assert_array_equal(ref[:, 0], res["yaw_rate_ref"][::step])
    assert np.max(np.abs(ref)) > 0.1  # the lane change steers: the reference is not trivially zero
    view = blueprint_views(bp)["Yaw rate"]
    assert (view["class"], view["origin"], view["contents"]) == ("TimeSeries", "/plots/yaw_rate", ["$origin/**"])
    assert static_value(data["/plots/yaw_rate/reference"], "SeriesLines:names") == ["yaw_rate_ref [rad/s]"]


def test_phase_plane(review):
    """State points are (beta, -scale beta_rate) of the decimated run; the band lines satisfy
    A beta + beta_dot = B1 and B2 (eq 32) once mapped back from the view."""
    res, step, (_, data, bp) = review
    frame = phase_frame([res["beta"][::step]], [res["beta_rate"][::step]])
    _, xy = column(data["/phase_plane/state"], "Points2D:positions", 2)
    np.testing.assert_allclose(xy[:, 0], res["beta"][::step], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(xy[:, 1], -frame.scale * res["beta_rate"][::step], rtol=1e-6, atol=1e-9)
    strips = static_value(data["/phase_plane/band"], "LineStrips2D:strips")
    assert len(strips) == 2
    for strip, b in zip(strips, (BAND.lower, BAND.upper)):
        p = np.asarray(strip)
        beta, beta_dot = p[:, 0], -p[:, 1] / frame.scale
        np.testing.assert_allclose(BAND.slope * beta + beta_dot, b, atol=1e-6)
    view = blueprint_views(bp)["Phase plane beta / beta_rate"]
    assert (view["class"], view["origin"]) == ("2D", "/phase_plane")
    bounds = static_value(bp[view["entity"] + "/VisualBounds2D"], "VisualBounds2D:range")[0]
    assert bounds["x_range"][1] == pytest.approx(frame.half_x, rel=1e-6)
    assert bounds["x_range"][1] >= np.max(np.abs(res["beta"]))
    # the band is left during the lane change, and the metrics say so
    m = res.metrics["metrics"]
    assert m["phase_plane_time_outside"]["value"] > 0.0 and m["phase_plane_max_excess"]["value"] > 0.0


def test_estimate_vs_truth_views(review):
    _, _, (_, data, bp) = review
    views = blueprint_views(bp)
    for w in WHEELS:
        v = views[f"mu_road_{w}: estimates vs truth"]
        assert v["class"] == "TimeSeries" and v["contents"] == [f"+ /est/mu_guess/mu_{w}", f"+ /plots/mu_road/{w}"]
    _, est = column(data["/est/mu_guess/mu_fl"], "Scalars:scalars")
    valid = est[:, 0][np.isfinite(est[:, 0])]
    assert valid[0] < 0.6 and valid[-1] > 0.99  # MuGuess: 0.5 -> 1.0 with tau 0.5 s over 3 s
    assert "Estimates" in blueprint_tabs(bp)


def test_review_blueprint_layout(review):
    _, _, (reader, _, bp) = review
    assert len(reader.blueprints()) == 1
    views = blueprint_views(bp)
    assert views["Car (follow)"]["class"] == views["Overview"]["class"] == "3D"
    eye = static_value(bp[views["Overview"]["entity"] + "/EyeControls3D"], "EyeControls3D:position")[0]
    assert eye[2] > 20.0  # the overview looks down on the course from above
    for name, origin in [("Sideslip", "/plots/sideslip"), ("Lateral acceleration", "/plots/lateral_acceleration"),
                         ("Sideslip rate", "/plots/sideslip_rate"), ("Slip ratio", "/plots/slip_ratio"),
                         ("Slip angle", "/plots/slip_angle"), ("Fx", "/plots/tyre_fx"), ("Fy", "/plots/tyre_fy"),
                         ("Torque fl", "/plots/torque/fl")]:
        assert (views[name]["class"], views[name]["origin"]) == ("TimeSeries", origin), name
    assert {"Handling", "Wheels", "Tyre forces", "Torques", "Estimates"} <= blueprint_tabs(bp)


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
    frame = phase_frame([ch["beta"]], [ch["beta_rate"]])
    assert isinstance(frame, PhaseFrame)
    rows = [s for rb in data["/phase_plane/band"] if "time" in rb.schema.names
            for s in rb.column("LineStrips2D:strips").to_pylist()]
    assert len(rows) == n
    for k in (0, n // 2, n - 1):
        lower = np.asarray(rows[k][0])
        slope = -np.diff(-lower[:, 1] / frame.scale) / np.diff(lower[:, 0])
        assert slope[0] == pytest.approx(a[k], rel=1e-5)
