"""End-to-end runs of the remaining manoeuvres and the multi-run procedures, as a user runs
them: ISO 3888-2 (clean run, speed search), ISO 7401 step steer, ISO 4138 circle, FMVSS 126
(SIS -> A -> series; shortened), plus the procedures' logic on synthetic runs.

Measured at writing (seed000_ev, dry asphalt): ISO 3888-2 highest passing speed 63.4 km/h (entry
62.9 km/h), a cone hit at 64.4 km/h; A = 22.9 deg; ISO 7401 yaw-rate response time 0.129 s, overshoot 2.3 %; ISO 4138
U = 1.05 deg/g over 0.5-2 m/s^2 (camber off, production sensors) vs the bicycle's 0.87.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim.cli import main
from vehsim.linear import bicycle_model
from vehsim.manoeuvres import fmvss126, speed_search

QUIET = {"output.rrd": False, "output.parquet": False}


# ---- ISO 3888-2 ----------------------------------------------------------------------------------
def test_iso3888_2_clean_run_at_60_kph(tmp_path):
    """scenarios/iso3888_2.toml as written (60 km/h, shaped path, feedforward driver, throttle
    released at the entry): no cone touched by the body footprint, course completed; the
    throttle release shows as zero driver torque from the entry on and a speed loss; the
    body stays within 0.2 m of the shaped path (measured 0.06 m)."""
    res = vehsim.run(vehsim.load_scenario(SCENARIOS / "iso3888_2.toml"), out=tmp_path)
    m = json.loads((tmp_path / "metrics.json").read_text())
    mm = m["metrics"]
    assert res.ok and m["track"]["standard"] == "ISO 3888-2"
    assert mm["cone_hits"]["value"] == 0 and mm["track_passed"]["value"] == 1.0
    assert mm["path_deviation_max"]["value"] < 0.2
    assert mm["entry_speed"]["value"] == pytest.approx(60 / 3.6, rel=0.02)
    after = res["x"] > 60.5
    assert np.all(res["driver.torque"][after] == 0.0)
    assert res["speed"][after][-1] < mm["entry_speed"]["value"] - 0.2


def test_speed_search_logic_on_a_synthetic_threshold():
    """Bisection on a run that passes below 63.3 km/h: the result passed, lies within tol
    of the threshold, every run is recorded; NaN when even lo fails."""
    def run(v):
        return speed_search.SpeedRun(v, v <= 63.3, 0 if v <= 63.3 else 2, v - 0.4, "ok", None)
    rep = speed_search.search(run, 40.0, 100.0, 1.0)
    assert 62.3 <= rep.speed_kph <= 63.3 and rep.entry_speed_kph == pytest.approx(rep.speed_kph - 0.4)
    assert [r.speed_kph for r in rep.runs][:2] == [40.0, 100.0] and len(rep.runs) == 8
    assert "| 100.00 | FAIL | 2 |" in rep.markdown("x")
    assert math.isnan(speed_search.search(run, 70.0, 90.0, 1.0).speed_kph)


def test_search_speed_cli_shortened(tmp_path):
    """`vehsim search-speed` on iso3888_2 in [55, 71] km/h at 8 km/h resolution (3 runs:
    55 and 63 pass, 71 fails): a run directory each, summary.json and summary.md."""
    code = main(["search-speed", str(SCENARIOS / "iso3888_2.toml"), "--lo", "55", "--hi", "71",
                 "--tol", "8", "--out", str(tmp_path), "--set", "output.rrd=false", "--quiet"])
    s = json.loads((tmp_path / "summary.json").read_text())
    assert code == 0
    assert s["highest_passing_speed"]["value"] == pytest.approx(63.0)
    assert [(r["speed_kph"], r["passed"]) for r in s["runs"]] == [(55.0, True), (71.0, False),
                                                                   (63.0, True)]
    assert all((tmp_path / f"v{v:06.2f}kph" / "metrics.json").is_file() for v in (55, 63, 71))
    assert "highest passing speed **63.00 km/h**" in (tmp_path / "summary.md").read_text()
    assert main(["search-speed", "iso3888_2", "--lo", "80", "--hi", "40"]) == 2


def test_speed_search_bisects_in_kph():
    """The speeds tried are the exact km/h midpoints of the bounds (no round trip through
    m/s: 63.75, not 63.74999...), and summary.md prints the result as the CLI does (to
    0.01 km/h: 63.75, not 63.7)."""
    tried = []

    def run(v):
        tried.append(v)
        return speed_search.SpeedRun(v, v <= 64.0, 0, v, "ok", None)
    rep = speed_search.search(run, 55.0, 71.0, 1.0)
    assert tried == [55.0, 71.0, 63.0, 67.0, 65.0, 64.0]
    assert rep.speed_kph == 64.0
    rep = speed_search.search(lambda v: speed_search.SpeedRun(v, v <= 63.8, 0, v, "ok", None),
                              55.0, 71.0, 0.25)
    assert rep.speed_kph == 63.75
    assert "highest passing speed **63.75 km/h** (measured entry speed 63.75 km/h)" in \
        rep.markdown("x")


@pytest.mark.parametrize("scenario", ["step_steer", "iso4138_circle"])
def test_search_speed_without_a_cone_course_is_bad_input(tmp_path, capsys, scenario):
    """A scenario without a cone course: exit 2 before anything runs, naming the file and
    track.kind with the allowed kinds."""
    out = tmp_path / "s"
    code = main(["search-speed", scenario, "--lo", "40", "--hi", "60", "--out", str(out),
                 "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"{scenario}.toml" in err and "track.kind" in err
    assert "iso3888_1" in err and "iso3888_2" in err
    assert not out.exists()


# ---- ISO 7401 ------------------------------------------------------------------------------------
def test_iso7401_step_steer_scenario_metrics():
    """scenarios/iso7401_step_steer.toml: [manoeuvre] step_steer writes the ISO 7401 measures.
    Plausibility bounds for a passenger car at 80 km/h: yaw-rate response time 0.05-0.3 s
    (measured 0.129 s), ay response time longer than yaw rate's (0.235 s), overshoots
    0-30 %, steady ay 4.0 +- 0.3 m/s^2 (the file's header)."""
    res = vehsim.run(vehsim.load_scenario(SCENARIOS / "iso7401_step_steer.toml", **QUIET))
    mm = res.metrics["metrics"]
    assert res.ok and res.metrics["manoeuvre"] == {"kind": "step_steer"}
    assert 0.05 < mm["yaw_rate_response_time"]["value"] < 0.3
    assert mm["ay_response_time"]["value"] > mm["yaw_rate_response_time"]["value"]
    assert 0.0 <= mm["yaw_rate_overshoot"]["value"] < 30.0
    assert 0.0 <= mm["ay_overshoot"]["value"] < 30.0
    assert mm["ay_steady_state"]["value"] == pytest.approx(4.0, abs=0.3)


# ---- ISO 4138 ------------------------------------------------------------------------------------
# ---- FMVSS 126 -----------------------------------------------------------------------------------
def _swd(amplitude, ratio1, ratio175, disp, a):
    return fmvss126.SwdRunResult(amplitude, 1.0, 2.9, 0.5, 2.0, ratio1, ratio175, disp,
                                 ratio1 <= 0.35 and ratio175 <= 0.20,
                                 None if amplitude < 5 * a - 1e-9 else disp >= 1.83)


def test_fmvss126_procedure_logic_on_synthetic_runs():
    """run_procedure: A = mean of the SIS tests rounded to 0.1 deg; the series 1.5A.. per
    direction; a run with a yaw ratio over 35 % fails its direction's series and the whole."""
    sis = {1: math.radians(20.04), -1: math.radians(-20.16)}
    calls = []

    def run_sis(d, k):
        return fmvss126.SisResult(sis[d], 0.1, 0.0, 100)

    def run_swd(amp, d, a):
        calls.append((d, round(amp / a, 2)))
        bad = d == -1 and amp >= 6 * a
        return _swd(amp, 0.4 if bad else 0.05, 0.01, 2.5, a)

    res = fmvss126.run_procedure(run_sis, run_swd, sis_repeats=2)
    assert math.degrees(res.a) == pytest.approx(20.1, abs=1e-9)          # (20.0 + 20.2) / 2
    n = len(fmvss126.amplitude_series(res.a))
    assert len(calls) == 2 * n and calls[0] == (1, 1.5) and calls[n] == (-1, 1.5)
    assert res.series_passed(1) and not res.series_passed(-1) and not res.series_passed()
    d = res.as_dict()
    assert d["series_passed"] == {"1": True, "-1": False} and d["passed"] is False
    assert "overall **FAIL**" in res.markdown("x")


def test_fmvss126_cli_shortened(tmp_path):
    """`vehsim fmvss126` shortened: one SIS test each way (A always comes from both
    directions), the first two runs (1.5 A, 2 A) of the counterclockwise series. A = 22.9
    +- 1.0 deg (the bundled SWD file's value; a linear-range check: 0.3 g / A must match the
    bicycle-model steady gain within 15 %); yaw ratios far inside the limits; run
    directories and summary.json / .md written; the shortened series is reported as
    incomplete (not pass), exit 0 (no run failed)."""
    code = main(["fmvss126", "--vehicle", "seed000_ev", "--out", str(tmp_path), "--directions",
                 "left", "--sis-repeats", "1", "--max-runs", "2", "--set", "output.rrd=false",
                 "--quiet"])
    s = json.loads((tmp_path / "summary.json").read_text())
    assert code == 0 and s["passed"] is None and s["result"] == "incomplete"
    assert s["series"]["1"]["complete"] is False and s["series"]["1"]["runs"] == 2
    assert [x["direction"] for x in s["sis"]] == [1, -1]
    assert "overall **incomplete**" in (tmp_path / "summary.md").read_text()
    assert s["a_deg"]["value"] == pytest.approx(22.9, abs=1.0)
    sc = vehsim.load_scenario(SCENARIOS / "fmvss126_sis.toml")
    bike = bicycle_model(sc.vehicle, sc.tyre, aligning=True)
    vx = 80 / 3.6
    swa_03g = 0.3 * 9.81 / (vx * bike.yaw_rate_gain(vx)) * sc.vehicle.steering.ratio
    assert s["a"]["value"] == pytest.approx(swa_03g, rel=0.15)
    assert [r["multiple"] for r in s["runs"]] == [1.5, 2.0]
    assert all(abs(r["yaw_ratio_1s"]) < 35 and abs(r["yaw_ratio_1_75s"]) < 20 for r in s["runs"])
    for name in ("sis_left_1", "sis_right_1", "swd_ccw_1.50A", "swd_ccw_2.00A"):
        assert (tmp_path / name / "metrics.json").is_file(), name
    assert "A = **22.9 deg**" in (tmp_path / "summary.md").read_text()


def test_fmvss126_cli_rollover_is_a_failed_run(tmp_path, capsys):
    """A CG 1.8 m high rolls over in the first sine-with-dwell run (1.5 A): no traceback;
    that run is a FAIL (stability failed, the cause in its row and in summary.md), the
    counterclockwise series stops there and fails, exit 1, summary.json / .md written."""
    code = main(["fmvss126", "--out", str(tmp_path), "--directions", "left", "--sis-repeats",
                 "1", "--set", "vehicle_set.mass.cg_height=1.8", "--set", "output.rrd=false",
                 "--set", "output.parquet=false", "--quiet"])
    assert code == 1
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["passed"] is False and s["result"] == "FAIL" and s["series_passed"] == {"1": False}
    (run,) = s["runs"]
    assert run["multiple"] == 1.5 and run["passed"] is False and run["passed_stability"] is False
    assert "swd_ccw_1.50A: run failed" in run["failure"] and "rolled" in run["failure"]
    assert "stopped after a failed run" in s["series"]["1"]["stopped"]
    assert "rolled" in (tmp_path / "summary.md").read_text()
    m = json.loads((tmp_path / "swd_ccw_1.50A" / "metrics.json").read_text())
    assert m["status"] == "failed"


def test_fmvss126_cli_failed_sis_test_is_a_clear_failure(tmp_path):
    """SIS runs cut to 1.5 s never reach 0.1 g, so no test gives an angle: no traceback, exit
    1, summary.json lists both failed tests with the reason, A is null, no series run."""
    code = main(["fmvss126", "--out", str(tmp_path), "--directions", "left", "--sis-repeats",
                 "1", "--set", "duration=1.5", "--set", "output.rrd=false", "--set",
                 "output.parquet=false", "--quiet"])
    assert code == 1
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["result"] == "FAIL" and s["a"]["value"] is None and s["runs"] == []
    assert [(f["direction"], f["test"]) for f in s["sis_failures"]] == [(1, 1), (-1, 1)]
    assert "sis_left_1: no A from this test" in s["sis_failures"][0]["cause"]
    assert "could **not** be determined" in (tmp_path / "summary.md").read_text()
