"""End-to-end manoeuvre runs from scenarios/: ISO 3888-1 with the path-following driver and
FMVSS 126 sine with dwell, as a user runs them (metrics.json, run.rrd).

ISO 3888-1 (seed000_ev, dry asphalt, path_follow with GNSS at 10 Hz + dead reckoning): a clean
run (no cone touched by the body footprint, course completed) at 60, 70 and 80 km/h entry;
path deviation over the coned length below 0.5 m. Measured at writing: 0 hits, max deviation
0.20 / 0.20 / 0.33 m at 60 / 70 / 80 km/h.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict

import numpy as np
import pytest
from rerun.chunk import RrdReader

import vehsim
from vehsim.api import run
from vehsim.scenario import load_scenario

from conftest import SCENARIOS


@pytest.fixture(scope="module")
def iso_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("iso3888_1")
    res = run(load_scenario(SCENARIOS / "iso3888_1.toml"), out=out)
    return out, res


def test_iso3888_1_80kph_clean_run_and_metrics(iso_run):
    out, res = iso_run
    assert res.ok
    m = json.loads((out / "metrics.json").read_text())
    mm = m["metrics"]
    for key in ("cone_hits", "first_cone_hit_time", "path_deviation_max", "path_deviation_rms",
                "track_passed", "track_completed", "entry_speed", "steering_effort",
                "chattering_cmd_torque_fl", "yaw_rate_error_max", "yaw_rate_error_rms",
                "peak_sideslip"):
        assert set(mm[key]) == {"value", "unit"}, key
    assert mm["cone_hits"]["value"] == 0 and m["track"]["cone_hits"] == []
    assert mm["track_passed"]["value"] == 1.0 and m["track"]["passed"] is True
    assert m["track"]["standard"] == "ISO 3888-1" and m["track"]["vehicle_width"] == 1.8
    assert m["manoeuvre"] == {"kind": "lane_change", "passed": True}
    assert mm["entry_speed"]["value"] == pytest.approx(80 / 3.6, rel=0.03)
    assert mm["path_deviation_max"]["value"] < 0.5
    assert 0 < mm["path_deviation_rms"]["value"] <= mm["path_deviation_max"]["value"]
    assert mm["path_deviation_max"]["unit"] == "m"


def test_iso3888_1_rrd_has_cones_and_reference_path(iso_run):
    out, res = iso_run
    reader = RrdReader(out / "run.rrd")
    data = defaultdict(list)
    for chunk in reader.stream().to_chunks():
        data[chunk.entity_path].append(chunk.to_record_batch())
    assert "/world/course/cones" in data and "/world/extra_paths/reference_path" in data
    n_cones = None
    for rb in data["/world/course/cones"]:
        if "InstancePoses3D:translations" in rb.schema.names:
            n_cones = len(rb.column("InstancePoses3D:translations").to_pylist()[0])
    lay = res.scenario.track_layout()
    assert n_cones == len(lay.cones) > 0
    pts = None
    for rb in data["/world/extra_paths/reference_path"]:
        if "LineStrips3D:strips" in rb.schema.names:
            pts = np.array(rb.column("LineStrips3D:strips").to_pylist()[0][0])
    assert pts is not None and pts[0, 0] < lay.x0 and pts[-1, 0] > lay.x_end


@pytest.mark.parametrize("speed", [60.0, 70.0])
def test_iso3888_1_clean_at_lower_speeds(speed):
    duration = (170.0 + 10.0) / (speed / 3.6)           # to 10 m past the exit at x = 170 m
    res = vehsim.run(load_scenario(SCENARIOS / "iso3888_1.toml", speed_kph=speed, duration=duration))
    mm = res.metrics["metrics"]
    assert res.ok and mm["cone_hits"]["value"] == 0 and mm["track_passed"]["value"] == 1.0
    assert mm["path_deviation_max"]["value"] < 0.5
    assert mm["entry_speed"]["value"] == pytest.approx(speed / 3.6, rel=0.03)


def test_fmvss126_swd_metrics(tmp_path):
    res = run(load_scenario(SCENARIOS / "fmvss126_swd.toml"), out=tmp_path)
    assert res.ok
    m = json.loads((tmp_path / "metrics.json").read_text())
    mm = m["metrics"]
    for key in ("swd_amplitude", "swd_t_bos", "swd_t_cos", "swd_peak_yaw_rate", "swd_yaw_ratio_1s",
                "swd_yaw_ratio_1_75s", "swd_lateral_displacement", "swd_passed", "swd_a",
                "swd_passed_stability", "swd_passed_responsiveness", "steering_effort",
                "yaw_rate_error_max", "peak_sideslip"):
        assert set(mm[key]) == {"value", "unit"}, key
    # 5 A with A = 22.9 deg: 114.5 deg; BOS when |SWA| reaches 5 deg
    # (t = 1 s + asin(5/114.5)/(2 pi 0.7))
    assert math.degrees(mm["swd_amplitude"]["value"]) == pytest.approx(114.5, abs=0.5)
    assert mm["swd_amplitude_over_a"]["value"] == pytest.approx(5.0, abs=0.02)
    t_bos = 1.0 + math.asin(5 / 114.5) / (2 * math.pi * 0.7)
    assert mm["swd_t_bos"]["value"] == pytest.approx(t_bos, abs=0.011)
    assert mm["swd_t_cos"]["value"] == pytest.approx(1.0 + 1 / 0.7 + 0.5, abs=0.011)
    assert mm["swd_yaw_ratio_1s"]["unit"] == "%"
    assert m["manoeuvre"]["kind"] == "sine_with_dwell" and m["manoeuvre"]["a_deg"] == 22.9
    assert m["manoeuvre"]["passed"] == bool(mm["swd_passed"]["value"])
