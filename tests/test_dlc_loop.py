"""The soak course (``[track] kind = "dlc_loop"``): a closed stadium with an ISO 3888-1
double lane change on each straight, which the path follower drives lap after lap.

References: the geometry itself (closure, lap length 2 L + 2 pi R, the lane-change offset of
ISO 3888-1, 3.5 m, towards the inside on both straights) and a driven lap."""

from __future__ import annotations

import math

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS


def _path(laps=2):
    sc = vehsim.load_scenario(SCENARIOS / "soak_dlc_loop.toml", **{"track.laps": laps})
    return sc, sc.track().path


def test_the_loop_is_closed_and_as_long_as_its_parts():
    sc, p = _path(laps=2)
    tr = sc.file.track
    seg = np.hypot(*np.diff(p, axis=0).T)
    assert seg.max() < 1.5 * tr.ds                                  # no jumps between the parts
    np.testing.assert_allclose(p[-1], p[0], atol=1e-9)              # back at the start after 2 laps
    straight = tr.lead_in + 110.0 + tr.run_out
    # arc length of the polyline: the lane changes add a little to the straights' 2 L
    assert seg.sum() / 2 == pytest.approx(2 * straight + 2 * math.pi * tr.radius, rel=0.01)


def test_the_lane_changes_go_to_the_inside_by_the_standards_offset():
    sc, p = _path(laps=1)
    tr = sc.file.track
    first = p[(p[:, 0] > tr.x0) & (p[:, 0] < tr.x0 + tr.lead_in + 110.0) & (p[:, 1] < tr.radius)]
    back = p[(p[:, 0] > tr.x0) & (p[:, 0] < tr.x0 + tr.lead_in + 110.0) & (p[:, 1] > tr.radius)]
    assert first[:, 1].max() - tr.y0 == pytest.approx(3.5, abs=0.6)      # left of the +x straight
    assert 2 * tr.radius - (back[:, 1].min() - tr.y0) == pytest.approx(3.5, abs=0.6)  # right of the -x one


def test_the_path_follower_drives_a_lap_and_the_lane_changes():
    sc = vehsim.load_scenario(SCENARIOS / "soak_dlc_loop.toml", duration=60.0,
                              **{"output.rrd": False, "output.parquet": False})
    res = vehsim.run(sc)
    assert res.ok, res.failure
    x, y = res["x"], res["y"]
    lap = 2 * (40 + 110 + 40) + 2 * math.pi * 60
    assert res.metrics["metrics"]["distance"]["value"] > lap                 # a lap in a minute
    assert y.max() == pytest.approx(2 * 60.0, abs=1.0) and y.min() > -1.0     # the straights' lines
    on_first, on_back = (x > 140) & (x < 290) & (y < 30), (x > 140) & (x < 290) & (y > 90)
    assert y[on_first].max() > 3.0 and y[on_back].min() < 2 * 60.0 - 3.0      # both lane changes driven
    assert np.abs(res["speed"][5000:] - 50 / 3.6).max() < 1.5
