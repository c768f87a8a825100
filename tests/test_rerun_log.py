"""Tests for vehsim.rerun_log: write an .rrd, read it back with the Rerun SDK (0.41), check it.

Reading back in 0.41: ``rerun.chunk.RrdReader(path)`` lists the stores in the file
(``recordings()`` / ``blueprints()``); ``reader.stream(store=...).to_chunks()`` yields
``Chunk`` objects whose ``to_record_batch()`` is a pyarrow RecordBatch with the time
column (``time``, duration[ns]) and one column per component (e.g. ``Scalars:scalars``).
"""

from __future__ import annotations

import time
from collections import defaultdict

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from vehsim.rerun_log import (
    CarGeometry,
    WHEELS,
    mu_colour,
    write_rrd,
)
from vehsim.rerun_log.geometry import quat_zyx, triangulate

WHEEL_QTYS = "kappa alpha fx fy fz mz mu_road steer susp_travel torque_motor torque_cmd torque_brake".split()

CAR = CarGeometry(
    body_half_size=(2.2, 0.9, 0.35),
    body_center=(0.1, 0.0, 0.15),
    wheel_positions=np.array([[1.3, 0.8, -0.2], [1.3, -0.8, -0.2], [-1.4, 0.8, -0.2], [-1.4, -0.8, -0.2]]),
    wheel_radius=0.31,
    wheel_width=0.22,
)
PATCHES = [
    (np.array([[0.0, -10.0], [40.0, -10.0], [40.0, 10.0], [0.0, 10.0]]), 0.2),
    # concave (L-shaped) patch, exercises the ear-clipping triangulation
    (np.array([[-20.0, 40.0], [20.0, 40.0], [20.0, 60.0], [0.0, 60.0], [0.0, 50.0], [-20.0, 50.0]]), 0.9),
]


def circle_channels(duration: float = 5.0, rate: float = 1000.0, radius: float = 50.0, speed: float = 20.0):
    """A car driving a circle of `radius` at constant `speed`, steer constant, wheels rolling at v/R."""
    n = int(round(duration * rate)) + 1
    t = np.arange(n) / rate
    r = radius
    yaw_rate = speed / r
    yaw = yaw_rate * t
    ch = {
        "t": t,
        "x": r * np.sin(yaw),
        "y": r * (1.0 - np.cos(yaw)),
        "z": np.full(n, 0.45),
        "roll": np.full(n, 0.02),
        "pitch": np.full(n, -0.01),
        "yaw": yaw,
        "vx": np.full(n, speed),
        "vy": np.zeros(n),
        "vz": np.zeros(n),
        "roll_rate": np.zeros(n),
        "pitch_rate": np.zeros(n),
        "yaw_rate": np.full(n, yaw_rate) + 1e-3 * np.sin(7.0 * t),  # non-constant so indexing is checked
        "ax": np.zeros(n),
        "ay": np.full(n, speed * yaw_rate),
        "beta": np.zeros(n),
        "speed": np.full(n, speed),
    }
    steer = np.arctan(2.7 / r)
    for i, w in enumerate(WHEELS):
        ch[f"omega_{w}"] = np.full(n, speed / CAR.wheel_radius)
        for q in WHEEL_QTYS:
            ch[f"{q}_{w}"] = 0.1 * np.sin(t + i + len(q))
        ch[f"steer_{w}"] = np.full(n, steer if w in ("fl", "fr") else 0.0)
        ch[f"susp_travel_{w}"] = 0.01 * np.sin(2.0 * t + i)
        ch[f"fz_{w}"] = np.full(n, 4000.0)
    ch["sensor.imu.yaw_rate"] = ch["yaw_rate"] + 0.001
    ch["est.vx"] = ch["vx"] * 0.99
    ch["cmd.steer"] = np.full(n, steer)
    ch["driver.throttle"] = np.full(n, 0.3)
    ch["wind_speed"] = np.zeros(n)  # off-contract channel -> plots/other
    return ch


def read_rrd(path):
    """{entity_path: [record batches]} of the recording store, and of the blueprint store."""
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1
    data: dict[str, list[pa.RecordBatch]] = defaultdict(list)
    for chunk in reader.stream().to_chunks():
        data[chunk.entity_path].append(chunk.to_record_batch())
    blueprints = reader.blueprints()
    bp: dict[str, list[pa.RecordBatch]] = defaultdict(list)
    if blueprints:
        for chunk in reader.stream(store=blueprints[0]).to_chunks():
            bp[chunk.entity_path].append(chunk.to_record_batch())
    return reader, data, bp


def column(batches: list[pa.RecordBatch], name: str, width: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(time [s], values (rows, width)) of one component over all temporal chunks, sorted by time."""
    times, values = [], []
    for rb in batches:
        if "time" not in rb.schema.names or name not in rb.schema.names:
            continue
        times.append(rb.column("time").to_numpy().astype("timedelta64[ns]").astype(np.int64) * 1e-9)
        arr = rb.column(name)
        while pa.types.is_list(arr.type) or pa.types.is_fixed_size_list(arr.type) or pa.types.is_large_list(arr.type):
            arr = arr.flatten()
        values.append(arr.to_numpy(zero_copy_only=False).reshape(-1, width))
    t = np.concatenate(times)
    v = np.concatenate(values)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def static_value(batches: list[pa.RecordBatch], name: str) -> list:
    """The component batch (list of instances) in the first row holding `name`."""
    for rb in batches:
        if name in rb.schema.names:
            return rb.column(name).to_pylist()[0]
    raise KeyError(name)


def blueprint_views(bp: dict[str, list[pa.RecordBatch]]) -> dict[str, dict]:
    """{display name: {"class", "origin", "contents"}} of the views in a blueprint store.

    0.41 stores each view as entity /view/<uuid> (ViewBlueprint:class_identifier, display_name,
    space_origin) with its query expressions in /view/<uuid>/ViewContents (ViewContents:query).
    """
    views = {}
    for entity, batches in bp.items():
        if entity.startswith("/view/") and entity.count("/") == 2:
            name = static_value(batches, "ViewBlueprint:display_name")[0]
            views[name] = {
                "class": static_value(batches, "ViewBlueprint:class_identifier")[0],
                "origin": "/" + static_value(batches, "ViewBlueprint:space_origin")[0].lstrip("/"),
                "contents": static_value(bp[f"{entity}/ViewContents"], "ViewContents:query"),
                "entity": entity,
            }
    return views


def blueprint_tabs(bp: dict[str, list[pa.RecordBatch]]) -> set[str]:
    """Display names of the blueprint's containers (tabs, grids)."""
    return {
        static_value(b, "ContainerBlueprint:display_name")[0]
        for e, b in bp.items()
        if e.startswith("/container/") and any("ContainerBlueprint:display_name" in rb.schema.names for rb in b)
    }


@pytest.fixture(scope="module")
def circle_run(tmp_path_factory):
    ch = circle_channels()
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    ref = np.column_stack((ch["x"], ch["y"], np.zeros_like(ch["x"])))
    out = write_rrd(path, ch, CAR, PATCHES, recording_name="circle", extra_paths={"reference_path": ref})
    return ch, out, read_rrd(out)


def test_entity_tree(circle_run):
    ch, out, (_, data, _) = circle_run
    assert out.exists() and out.stat().st_size > 0
    expected = [
        "/world",
        "/world/car",
        "/world/car/body",
        "/world/trajectory",
        "/world/road/patch_0",
        "/world/road/patch_1",
        "/world/road/patch_0/outline",
        "/world/extra_paths/reference_path",
        "/world/cameras/chase",
        "/world/cameras/top",
        "/world/cameras/overview",
        "/world/car_marker",
        "/review/metrics",
        "/plots/yaw_rate",
        "/plots/ay",
        "/plots/beta",
        "/plots/speed",
        "/plots/wheel_speed",
        "/plots/slip_ratio",
        "/plots/tyre_fz",
        "/plots/steer",
        "/sensor/no_unit",
        "/cmd/no_unit",
        "/plots/other/wind_speed",
    ]
    for w in WHEELS:
        expected += [
            f"/world/car/wheel_{w}",
            f"/world/car/wheel_{w}/rim",
            f"/world/car/wheel_{w}/rim/tyre",
            f"/world/car/wheel_{w}/rim/spokes",
            f"/world/car/wheel_{w}/force",
            f"/plots/torque/{w}",
        ]
    missing = [e for e in expected if e not in data]
    assert not missing, missing
    # archetypes are where they should be
    assert any("Mesh3D:triangle_indices" in rb.schema.names for rb in data["/world/car/body"])
    assert any("Cylinders3D:radii" in rb.schema.names for rb in data["/world/car/wheel_fl/rim/tyre"])
    assert any("Mesh3D:triangle_indices" in rb.schema.names for rb in data["/world/road/patch_1"])
    assert any("Pinhole:image_from_camera" in rb.schema.names for rb in data["/world/cameras/chase"])
    assert static_value(data["/world/road/patch_0/outline"], "LineStrips3D:labels") == ["mu = 0.20"]


def test_scalar_rows_and_values(circle_run):
    """Plots hold the channels in engineering units: deg/s, kN; one entity per plot, one
    column per series (wheels in order fl, fr, rl, rr)."""
    ch, _, (_, data, _) = circle_run
    n = ch["t"].shape[0]
    t, v = column(data["/plots/yaw_rate"], "Scalars:scalars")
    assert v.shape == (n, 1)
    np.testing.assert_allclose(t, ch["t"], atol=1e-9)
    for k in (0, 1234, n - 1):
        assert v[k, 0] == pytest.approx(np.degrees(ch["yaw_rate"][k]), rel=1e-12)
    _, fz = column(data["/plots/tyre_fz"], "Scalars:scalars", 4)
    assert fz.shape == (n, 4) and np.all(fz == 4.0)                       # 4000 N -> 4 kN
    _, kappa = column(data["/plots/slip_ratio"], "Scalars:scalars", 4)
    np.testing.assert_allclose(kappa[:, 2], 100.0 * ch["kappa_rl"], rtol=1e-12)   # -> %
    assert static_value(data["/plots/slip_ratio"], "SeriesLines:names") == list(WHEELS)
    _, s = column(data["/sensor/no_unit"], "Scalars:scalars")
    np.testing.assert_array_equal(s[:, 0], ch["sensor.imu.yaw_rate"])


def test_transforms(circle_run):
    ch, _, (_, data, _) = circle_run
    n = ch["t"].shape[0]
    k = 3210
    _, trans = column(data["/world/car"], "Transform3D:translation", 3)
    _, quat = column(data["/world/car"], "Transform3D:quaternion", 4)
    assert trans.shape == (n, 3) and quat.shape == (n, 4)
    np.testing.assert_allclose(trans[k], [ch["x"][k], ch["y"][k], ch["z"][k]], rtol=1e-6, atol=1e-5)
    q_exp = quat_zyx(ch["roll"][k : k + 1], ch["pitch"][k : k + 1], ch["yaw"][k : k + 1])[0]
    assert abs(abs(np.dot(quat[k], q_exp)) - 1.0) < 1e-6  # same rotation (q and -q)

    # front-left hub: design centre + suspension travel, steered about z
    _, hub = column(data["/world/car/wheel_fl"], "Transform3D:translation", 3)
    _, hub_q = column(data["/world/car/wheel_fl"], "Transform3D:quaternion", 4)
    np.testing.assert_allclose(hub[k], CAR.wheel_positions[0] + [0, 0, ch["susp_travel_fl"][k]], atol=1e-6)
    np.testing.assert_allclose(2.0 * np.arctan2(hub_q[k, 2], hub_q[k, 3]), ch["steer_fl"][k], atol=1e-6)

    # rim spin = trapezoidal integral of omega (constant here -> omega * t), about the axle y
    _, rim_q = column(data["/world/car/wheel_rr/rim"], "Transform3D:quaternion", 4)
    spin = 2.0 * np.arctan2(rim_q[k, 1], rim_q[k, 3])
    expected = ch["omega_rr"][k] * ch["t"][k]
    assert abs(np.angle(np.exp(1j * (spin - expected)))) < 1e-5


def test_blueprint_in_file(circle_run):
    _, _, (reader, _, bp) = circle_run
    assert len(reader.blueprints()) == 1
    assert reader.blueprints()[0].application_id == reader.recordings()[0].application_id == "vehsim"
    views = {name: v["class"] for name, v in blueprint_views(bp).items()}
    for name in ("Chase camera", "Top-down camera", "Course overview"):
        assert views[name] == "3D", name
    for name in ("Yaw rate [deg/s]", "Wheel spin rate [rpm]", "Tyre Fy [kN]", "Torques fl [N m]", "sensor",
                 "Roll and pitch angle [deg]"):
        assert views[name] == "TimeSeries", name
    assert views["Result"] == "TextDocument"
    tabs = blueprint_tabs(bp)
    assert {"Handling", "Vehicle motion", "Wheels", "Tyre forces", "Torques", "ECU channels"} <= tabs
    assert static_value(bp["/time_panel"], "TimePanelBlueprint:timeline") == ["time"]


def test_missing_optional_channels(tmp_path):
    n = 500
    t = np.arange(n) * 1e-3
    ch = {"t": t, "x": 10.0 * t, "y": np.zeros(n), "yaw_rate": np.zeros(n), "omega_fl": np.full(n, 30.0), "cmd.torque": t}
    out = write_rrd(tmp_path / "sparse.rrd", ch, CAR)  # no z/attitude, no patches, no extra paths
    _, data, bp = read_rrd(out)
    assert "/world/car" in data and "/world/car/wheel_rr" in data and "/world/trajectory" in data
    assert "/world/car/wheel_fl/rim" in data and "/world/car/wheel_fr/rim" not in data  # no omega_fr -> no spin
    assert "/world/car/wheel_fl/force" not in data
    _, spin = column(data["/plots/wheel_speed"], "Scalars:scalars")
    assert spin.shape == (n, 1)                                   # only the wheel that has a channel
    assert static_value(data["/plots/wheel_speed"], "SeriesLines:names") == ["fl"]
    assert not any(e.startswith("/world/road") for e in data)
    _, v = column(data["/cmd/no_unit"], "Scalars:scalars")
    np.testing.assert_array_equal(v[:, 0], t)
    names = {static_value(b, "ViewBlueprint:display_name")[0] for e, b in bp.items() if e.count("/") == 2 and e.startswith("/view/")}
    assert "Yaw rate [deg/s]" in names and "cmd" in names and "Tyre Fx [kN]" not in names

    # time only: still a valid file with the car at the origin
    out2 = write_rrd(tmp_path / "t_only.rrd", {"t": t}, CAR)
    _, data2, _ = read_rrd(out2)
    assert "/world/car/body" in data2 and "/world/trajectory" not in data2


def test_bad_input(tmp_path):
    with pytest.raises(ValueError, match="'t'"):
        write_rrd(tmp_path / "a.rrd", {"x": np.zeros(3)}, CAR)
    with pytest.raises(ValueError, match="samples"):
        write_rrd(tmp_path / "b.rrd", {"t": np.zeros(3), "x": np.zeros(4)}, CAR)
    with pytest.raises(ValueError, match="polygon"):
        write_rrd(tmp_path / "c.rrd", {"t": np.zeros(3)}, CAR, [(np.zeros((2, 2)), 0.5)])
    with pytest.raises(ValueError, match="extra path"):
        write_rrd(tmp_path / "d.rrd", {"t": np.zeros(3)}, CAR, extra_paths={"ref": np.zeros(5)})
    assert not list(tmp_path.glob("*.rrd"))  # validated before the file is opened


def test_two_runs_in_one_process_do_not_interfere(tmp_path):
    a = circle_channels(duration=0.2)
    b = circle_channels(duration=0.4, radius=30.0)
    pa_ = write_rrd(tmp_path / "a.rrd", a, CAR, recording_name="a")
    pb = write_rrd(tmp_path / "b.rrd", b, CAR, recording_name="b")
    ra, da, _ = read_rrd(pa_)
    rb, db, _ = read_rrd(pb)
    assert ra.recordings()[0].recording_id != rb.recordings()[0].recording_id
    _, ya = column(da["/plots/yaw_rate"], "Scalars:scalars")
    _, yb = column(db["/plots/yaw_rate"], "Scalars:scalars")
    np.testing.assert_allclose(ya[:, 0], np.degrees(a["yaw_rate"]), rtol=1e-12)
    np.testing.assert_allclose(yb[:, 0], np.degrees(b["yaw_rate"]), rtol=1e-12)
    assert static_value(da["/__properties"], "RecordingInfo:name") == ["a"]
    assert static_value(db["/__properties"], "RecordingInfo:name") == ["b"]


def test_write_speed_20k_rows_150_channels(tmp_path):
    ch = circle_channels(duration=20.0)
    k = 0
    while len(ch) < 151:  # pad with ECU channels up to ~150 channels
        ch[f"{('sensor', 'est', 'cmd', 'driver')[k % 4]}.pad{k}"] = np.cos(k * ch["t"])
        k += 1
    t0 = time.perf_counter()
    write_rrd(tmp_path / "big.rrd", ch, CAR, PATCHES)
    elapsed = time.perf_counter() - t0
    print(f"write_rrd 20001 rows x {len(ch)} channels: {elapsed:.3f} s")
    assert elapsed < 5.0  # target is < 1.5 s; generous bound so a loaded CI box does not flake


def test_helpers():
    # Z-Y-X quaternion equals Rz(yaw) Ry(pitch) Rx(roll)
    r, p, y = 0.3, -0.2, 1.1
    q = quat_zyx(np.array([r]), np.array([p]), np.array([y]))[0]
    x_, y_, z_, w_ = q
    rot_q = np.array(
        [
            [1 - 2 * (y_**2 + z_**2), 2 * (x_ * y_ - z_ * w_), 2 * (x_ * z_ + y_ * w_)],
            [2 * (x_ * y_ + z_ * w_), 1 - 2 * (x_**2 + z_**2), 2 * (y_ * z_ - x_ * w_)],
            [2 * (x_ * z_ - y_ * w_), 2 * (y_ * z_ + x_ * w_), 1 - 2 * (x_**2 + y_**2)],
        ]
    )
    cx, sx, cy, sy, cz, sz = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    np.testing.assert_allclose(rot_q, rz @ ry @ rx, atol=1e-12)

    # ear clipping covers a concave polygon exactly (area check), either winding
    poly = PATCHES[1][0]
    for pts in (poly, poly[::-1]):
        tris = triangulate(pts)
        assert tris.shape == (len(pts) - 2, 3)
        a = pts[tris[:, 1]] - pts[tris[:, 0]]
        b = pts[tris[:, 2]] - pts[tris[:, 0]]
        area = 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum()
        assert area == pytest.approx(40 * 10 + 20 * 10)

    # colour map: low mu light, high mu dark
    assert sum(mu_colour(0.1)) > sum(mu_colour(0.5)) > sum(mu_colour(1.2))
    assert mu_colour(-1.0) == mu_colour(0.1) and mu_colour(5.0) == mu_colour(1.2)


def test_y_ranges_get_two_labelled_grid_lines():
    """The viewer labels a power-of-ten y step only when at most ~6 of its lines fit: every
    range is widened (never narrowed) to hold two lines of such a step."""
    import math

    from vehsim.rerun_log.series import axis_and_legend, two_labelled_ticks
    rng = np.random.default_rng(3)
    for _ in range(2000):
        lo = rng.normal() * 10.0 ** rng.integers(-3, 4)
        hi = lo + abs(rng.normal()) * 10.0 ** rng.integers(-3, 4) + 1e-6
        a, b = two_labelled_ticks(lo, hi)
        assert a <= lo and b >= hi
        assert (b - a) <= 2.0 * (hi - lo) * 10 + 1e-9          # widened by at most about one grid step
        if (a, b) != (lo, hi):
            assert a < lo or b > hi
        steps = [10.0 ** k for k in range(-12, 12) if (b - a) / 10.0 ** k <= 6 + 1e-9]
        step = steps[0]
        lines = math.floor(b / step + 1e-9) - math.ceil(a / step - 1e-9) + 1
        assert lines >= 2 or (a, b) == (lo, hi), (lo, hi, a, b, step)   # unless the data would shrink below 60 %
        assert (hi - lo) / (b - a) >= 0.6 - 1e-9
    (y0, y1), corner = axis_and_legend(np.column_stack((np.linspace(0.0, 0.7, 50), np.linspace(0.0, 0.5, 50))))
    assert y0 < 0.0 and y1 > 0.7 * 1.2          # head room above the data for a two-row legend
