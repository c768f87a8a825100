"""A run that diverges or whose plug-in fails stops, is marked failed with time and cause,
and still writes everything it recorded."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq

import vehsim
from conftest import SCENARIOS


def _run(tmp_path, controller: str, **options):
    sc = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", duration=3.0, speed_kph=50.0, **{
        "controller.name": controller, "controller.options": options})
    return vehsim.run(sc, tmp_path / "run")


def test_nan_torque_stops_the_run_and_keeps_the_data(tmp_path):
    res = _run(tmp_path, "plugins_for_tests:NanTorque", at=0.5)
    assert res.status == "failed"
    # refused where the plug-in hands it over, named, before the car ever sees it
    assert "'nan_torque'" in res.failure["cause"] and "torque_fl = nan" in res.failure["cause"]
    assert abs(res.failure["time"] - 0.5) < 1e-9
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["status"] == "failed" and metrics["failure"]["cause"] == res.failure["cause"]
    table = pq.read_table(tmp_path / "run" / "timeseries.parquet")
    t = table.column("t").to_numpy()
    assert t.size == res.channels["t"].size and t[-1] >= 0.5
    assert np.all(np.isfinite(table.column("vx").to_numpy()[:-1]))
    assert (tmp_path / "run" / "run.rrd").stat().st_size > 0


def test_plugin_exception_stops_the_run_and_keeps_the_data(tmp_path):
    res = _run(tmp_path, "plugins_for_tests:Raises", at=0.3)
    assert res.status == "failed"
    assert "RuntimeError" in res.failure["cause"] and "on purpose" in res.failure["cause"]
    assert res.failure["time"] == np.float64(0.3) or abs(res.failure["time"] - 0.3) < 1e-9
    assert res.channels["t"][-1] >= 0.3
    assert (tmp_path / "run" / "timeseries.parquet").is_file()


def test_a_driver_that_raises_fails_the_run_and_keeps_the_data(tmp_path):
    """The slip_hold rig needs GNSS: without it the driver raises after 1 s, and that is a
    failed run with its cause, not a crash."""
    sc = vehsim.load_scenario(SCENARIOS / "speed_estimation_launch.toml", duration=2.0,
                              **{"sensors.gnss.enabled": False, "output.rrd": False})
    res = vehsim.run(sc, tmp_path / "run")
    assert res.status == "failed" and "driver 'slip_hold'" in res.failure["cause"]
    assert "no GNSS fix" in res.failure["cause"] and res.failure["time"] > 1.0
    assert (tmp_path / "run" / "metrics.json").is_file() and res["t"][-1] > 1.0


def test_a_plug_in_that_cannot_start_fails_the_run_at_zero(tmp_path):
    sc = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", duration=1.0,
                              **{"estimator.name": "plugins_for_tests:ResetFails"})
    res = vehsim.run(sc, tmp_path / "run")
    assert res.status == "failed" and res.failure["time"] == 0.0
    assert "reset" in res.failure["cause"] and "no calibration for this car" in res.failure["cause"]
    assert (tmp_path / "run" / "metrics.json").is_file()


def test_a_command_for_three_wheels_is_refused(tmp_path):
    res = _run(tmp_path, "plugins_for_tests:ThreeWheels")
    assert res.status == "failed" and "shape (3,), not (4,)" in res.failure["cause"]
