"""vehsim sweep and vehsim compare."""

from __future__ import annotations

import csv
import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from conftest import SCENARIOS
from test_rerun_log import blueprint_views, column, read_rrd, static_value
from vehsim.cli import main
from vehsim.channels import display_unit
from vehsim.study import STUDY_OVERLAY, STUDY_RRD, write_study_rrd


def test_sweep_grid_in_parallel_with_a_failed_point(tmp_path, capsys):
    """A 2 x 2 grid in 2 processes: four run directories, a summary (CSV and Parquet) with
    one row per point; a point whose plug-in fails is recorded and the others still run."""
    code = main(["sweep", str(SCENARIOS / "straight_coast.toml"), "--out", str(tmp_path), "--jobs", "2",
                 "--quiet", "--grid", "initial.speed_kph=30,50", "--grid", "duration=0.4,0.5",
                 "--grid", 'controller.name="passthrough","plugins_for_tests:Raises"'])
    assert code == 1  # some points failed
    rows = list(csv.DictReader((tmp_path / "summary.csv").open()))
    assert len(rows) == 8
    ok = [r for r in rows if r["status"] == "ok"]
    bad = [r for r in rows if r["status"] == "failed"]
    assert len(ok) == 4 and len(bad) == 4 and all("on purpose" in r["failure"] for r in bad)
    for r in ok:
        m = json.loads((tmp_path.joinpath(r["run_dir"].split("/")[-1]) / "metrics.json").read_text())
        assert m["metrics"]["final_speed"]["value"] == pytest.approx(float(r["initial.speed_kph"]) / 3.6, rel=0.03)
    table = pq.read_table(tmp_path / "summary.parquet")
    assert table.num_rows == 8 and "final_speed [m/s]" in table.column_names
    # every point that recorded something (the failed ones stop at 0.3 s) is in study.rrd
    _, data, _ = read_rrd(tmp_path / STUDY_RRD)
    runs = {e.split("/")[2] for e in data if e.startswith("/runs/")}
    assert runs == {r["run_dir"].split("/")[-1] for r in rows}


def test_sweep_bad_grid_value_is_exit_2(tmp_path, capsys):
    code = main(["sweep", str(SCENARIOS / "straight_coast.toml"), "--out", str(tmp_path / "s"),
                 "--grid", "initial.speed_kph=30,-5"])
    assert code == 2
    assert "initial.speed_kph" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_compare_two_runs(tmp_path, capsys):
    for name, kph in (("slow", 40), ("fast", 80)):
        assert main(["run", str(SCENARIOS / "step_steer.toml"), "--out", str(tmp_path / name), "--quiet",
                     "--duration", "2", "--set", f"initial.speed_kph={kph}", "--set", "output.rrd=false"]) == 0
    capsys.readouterr()
    assert main(["compare", str(tmp_path / "slow"), str(tmp_path / "fast"), "--out", str(tmp_path / "cmp")]) == 0
    text = capsys.readouterr().out
    assert "| metric | slow | fast |" in text and "max_abs_ay [m/s^2]" in text
    assert (tmp_path / "cmp" / "compare.md").read_text().count("|") > 20
    for png in ("compare_channels.png", "compare_trajectory.png"):
        assert (tmp_path / "cmp" / png).stat().st_size > 10_000
    _, data, bp = read_rrd(tmp_path / "cmp" / STUDY_RRD)
    assert "/runs/slow/plots/yaw_rate" in data and "/runs/fast/world/trajectory" in data
    assert blueprint_views(bp)["Course overview"]["class"] == "3D"


def test_study_rrd_side_by_side(tmp_path):
    """Two runs in one recording: each under runs/<label>/, its channels decimated to 200 Hz,
    one overlay view per key channel holding both runs, trajectories in one 3D view and both
    phase-plane trajectories in one 2D view."""
    import vehsim

    dirs = []
    for name, kph in (("slow", 50), ("fast", 90)):
        sc = vehsim.load_scenario(SCENARIOS / "step_steer.toml", duration=2.0,
                                  speed_kph=kph, **{"output.rrd": False})
        vehsim.run(sc, tmp_path / name)
        dirs.append(tmp_path / name)
    path = write_study_rrd(dirs, tmp_path / "study.rrd")
    reader, data, bp = read_rrd(path)
    assert len(reader.blueprints()) == 1
    for label in ("slow", "fast"):
        table = pq.read_table(tmp_path / label / "timeseries.parquet")
        for channel, _ in STUDY_OVERLAY:
            _, v = column(data[f"/runs/{label}/plots/{channel}"], "Scalars:scalars",
                          2 if channel == "yaw_rate" else 1)
            factor = display_unit(channel, "rad" if channel.startswith("driver.") else None)[1]
            np.testing.assert_allclose(v[:, 0], factor * table.column(channel).to_numpy()[::5], rtol=1e-12)
        # the reference rides with the yaw rate, in the same units
        _, yr = column(data[f"/runs/{label}/plots/yaw_rate"], "Scalars:scalars", 2)
        np.testing.assert_allclose(yr[:, 1], np.degrees(table.column("yaw_rate_ref").to_numpy()[::5]), rtol=1e-12)
        assert static_value(data[f"/runs/{label}/plots/yaw_rate"], "SeriesLines:names") == [label, f"{label} reference"]
        traj = np.asarray(static_value(data[f"/runs/{label}/world/trajectory"], "LineStrips3D:strips")[0])
        assert traj[-1, 0] == pytest.approx(table.column("x").to_numpy()[::5][-1], rel=1e-6)
        for e in ("world/car", "world/car/body", "world/label", "phase_plane/trajectory", "phase_plane/state"):
            assert f"/runs/{label}/{e}" in data, e
    assert any(e.startswith("/world/road/patch_") for e in data)          # the runs' road is drawn
    # the faster run yaws faster: the two overlaid series really differ
    _, slow = column(data["/runs/slow/plots/yaw_rate"], "Scalars:scalars", 2)
    _, fast = column(data["/runs/fast/plots/yaw_rate"], "Scalars:scalars", 2)
    assert fast[-1, 0] > 1.2 * slow[-1, 0] > 0
    views = blueprint_views(bp)
    for channel, title in STUDY_OVERLAY:
        unit = display_unit(channel, "rad" if channel.startswith("driver.") else None)[0]
        v = views[f"{title} [{unit}]"]
        assert v["class"] == "TimeSeries"
        assert v["contents"] == [f"+ /runs/{label}/plots/{channel}" for label in ("slow", "fast")]
    overview = views["Course overview"]
    assert overview["class"] == "3D" and "+ /runs/fast/world/**" in overview["contents"]
    phase = views["Phase plane beta / beta_rate [deg, deg/s]"]
    assert phase["class"] == "2D" and "+ /runs/fast/phase_plane/**" in phase["contents"]


def test_study_labels_do_not_overlap():
    from vehsim.rerun_log.study import spread_labels

    ends = np.array([[100.0, 0.0], [100.5, 0.2], [99.0, 0.1], [40.0, 0.0]])
    pos = spread_labels(ends, 2.0)
    near = pos[:3]                                             # the three ends close together
    gaps = np.diff(np.sort(near[:, 1]))
    assert np.all(gaps >= 2.0 - 1e-12)
    np.testing.assert_array_equal(pos[:, 0], ends[:, 0])       # moved across only
    assert pos[3, 1] == 0.0                                    # a label far away stays put


def test_study_labels_are_unique(tmp_path):
    from vehsim.study import _unique_labels

    dirs = [tmp_path / "a" / "run", tmp_path / "b" / "run", tmp_path / "c"]
    assert _unique_labels(dirs) == ["a_run", "b_run", "c"]
