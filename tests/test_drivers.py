"""Driver plug-ins: path follower on the plant, trace replay, sine-with-dwell profile timing.

Path follower (seed000_ev on dry asphalt, GNSS 10 Hz with the production noise and 50 ms
latency, pose from GNSS + dead reckoning; preview 0.5 s, gain 1.6 as in iso3888_1.toml): on
a straight path at 80 km/h, starting 0.5 m off it, |deviation| < 0.08 m from 1.5 s on (GNSS
noise sets the floor; measured 0.053 m) and mean |deviation| < 0.03 m; on a circle of
R = 100 m at 60 km/h (ay about 2.8 m/s^2), |deviation| < 0.25 m from 1 s on (measured 0.17 m:
the preview law's steady offset to the inside, about 0.13 m).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehsim.drivers import OpenLoopDriver, OpenLoopOptions, ReplayDriver
from vehsim.errors import ConfigError
from vehsim.manoeuvres import fmvss126
from vehsim.metrics import distance_to_polyline
from conftest import plugin_context
from vehsim.ecu_api import SensorFrame, Track
from vehsim.plugins import create
from vehsim.profiles import Profile, profile_value
from vehsim.scenario import Scenario, scenario_from_dict
from vehsim.sim import simulate


def _follow(monkeypatch, path, speed_kph, duration, initial=None):
    """Run path_follow on ``path`` (patched in place of the scenario's course)."""
    data = {"name": "pf", "vehicle": "seed000_ev", "duration": duration, "seed": 3,
            "initial": {"speed_kph": speed_kph, **(initial or {})},
            "track": {"kind": "iso3888_1"},       # any course; its path is replaced below
            "driver": {"name": "path_follow",
                       "options": {"speed_kph": speed_kph, "preview_time": 0.5, "gain": 1.6}},
            "sensors": {"preset": "production", "gnss": {"enabled": True}}}
    monkeypatch.setattr(Scenario, "track", lambda self: Track(path=path))
    res = simulate(scenario_from_dict(data))
    assert res.ok, res.failure
    return res


def test_path_follow_straight(monkeypatch):
    path = np.array([[-50.0, 0.0], [500.0, 0.0]])
    res = _follow(monkeypatch, path, 80.0, 6.0, {"y": 0.5})
    d = distance_to_polyline(res["x"], res["y"], path)
    late = np.abs(d[res["t"] >= 1.5])
    assert late.max() < 0.08, f"max |deviation| after 1.5 s: {late.max():.3f} m"
    assert late.mean() < 0.03


def test_path_follow_circle(monkeypatch):
    r = 100.0
    phi = np.linspace(0.0, 1.5 * math.pi, 2000)
    arc = np.stack([r * np.sin(phi), r * (1.0 - np.cos(phi))], axis=1)   # left turn from (0, 0)
    path = np.vstack([[[-40.0, 0.0]], arc])
    res = _follow(monkeypatch, path, 60.0, 12.0)
    d = distance_to_polyline(res["x"], res["y"], path)
    late = np.abs(d[res["t"] >= 1.0])
    assert res["ay"][-1000:].mean() == pytest.approx((60 / 3.6) ** 2 / r, rel=0.1)
    assert late.max() < 0.25, f"max |deviation| on the circle: {late.max():.3f} m"


def test_path_follow_needs_gnss_and_track():
    base = {"name": "pf", "vehicle": "seed000_ev", "duration": 1.0, "driver": {"name": "path_follow"}}
    with pytest.raises(ConfigError, match="track.kind"):
        scenario_from_dict(base)
    with pytest.raises(ConfigError, match="gnss"):
        scenario_from_dict(base | {"track": {"kind": "iso3888_1"}})


def _frame(t=0.0) -> SensorFrame:
    z = np.zeros(4)
    return SensorFrame(t=t, accel=np.zeros(3), gyro=np.zeros(3), wheel_speed=z, wheel_accel=z,
                       steer=z, steering_wheel_angle=0.0, motor_torque=z, brake_pressure=z)


def test_replay_csv_reproduces_trace(tmp_path):
    t = np.linspace(0.0, 4.0, 81)
    swa = 40.0 * np.sin(2 * math.pi * 0.4 * t) + 5.0 * t
    brake = np.where(t > 3.0, 20.0, 0.0)
    csv = tmp_path / "trace.csv"
    np.savetxt(csv, np.column_stack([t, swa, brake]), delimiter=",",
               header="t,steering_wheel_angle_deg,brake_pressure", comments="")
    drv = create("driver", "replay", {"file": str(csv), "replay_brake": True})
    assert isinstance(drv, ReplayDriver)
    drv.reset(plugin_context("seed000_ev", period=0.01))
    for tq in np.linspace(0.0, 5.0, 101):
        d = drv.update(float(tq), _frame(tq))
        assert math.degrees(d.steering_wheel_angle) == pytest.approx(np.interp(tq, t, swa), abs=1e-9)
        assert d.brake_pressure == pytest.approx(np.interp(tq, t, brake))
    with pytest.raises(ConfigError, match="trace file not found"):
        create("driver", "replay", {"file": str(tmp_path / "none.csv")})


def test_replay_parquet_run_reproduces_recorded_steering(tmp_path):
    """Record an open-loop sine run, replay its driver.steering_wheel_angle: same demand."""
    import vehsim

    src = {"name": "src", "vehicle": "seed000_ev", "duration": 2.0, "initial": {"speed_kph": 50.0},
           "driver": {"name": "open_loop", "options": {
               "speed_kph": 50.0, "steer": {"kind": "sine", "amplitude": 20.0, "frequency": 1.0,
                                            "start": 0.2}}},
           "output": {"rrd": False}}
    a = vehsim.run(scenario_from_dict(src), out=tmp_path / "a")
    rep = src | {"driver": {"name": "replay", "options": {
        "speed_kph": 50.0, "file": str(tmp_path / "a" / "timeseries.parquet")}}}
    b = simulate(scenario_from_dict(rep))
    np.testing.assert_allclose(b["driver.steering_wheel_angle"], a["driver.steering_wheel_angle"],
                               atol=1e-12)
    np.testing.assert_allclose(b["yaw_rate"], a["yaw_rate"], atol=1e-9)


def test_sine_dwell_profile_timing():
    p = Profile(kind="sine_dwell", amplitude=150.0, start=1.0)
    ev = fmvss126.timing()
    assert profile_value(p, 0.99) == 0.0
    assert profile_value(p, 1.0 + ev.first_peak) == pytest.approx(150.0)
    assert profile_value(p, 1.0 + ev.sign_change) == pytest.approx(0.0, abs=1e-9)
    for tau in np.linspace(ev.second_peak, ev.dwell_end - 1e-6, 7):   # the 500 ms dwell
        assert profile_value(p, 1.0 + tau) == pytest.approx(-150.0)
    assert ev.completion == pytest.approx(1 / 0.7 + 0.5)
    assert profile_value(p, 1.0 + ev.completion - 1e-4) == pytest.approx(0.0, abs=0.1)
    assert profile_value(p, 1.0 + ev.completion + 0.1) == 0.0
    tt = np.linspace(0.0, 4.0, 401)
    np.testing.assert_allclose([profile_value(p, x) for x in tt],
                               fmvss126.sine_with_dwell(tt, 150.0, t_start=1.0))
    mirrored = Profile(kind="sine_dwell", amplitude=150.0, start=1.0, direction=-1)
    assert profile_value(mirrored, 1.0 + ev.first_peak) == pytest.approx(-150.0)
    # the driver gives the profile in deg of steering wheel as rad
    drv = OpenLoopDriver(OpenLoopOptions(steer=p))
    assert drv.update(1.0 + ev.first_peak, _frame()).steering_wheel_angle == pytest.approx(math.radians(150))
    # plain sine keeps its 0.5 Hz default
    assert profile_value(Profile(kind="sine", amplitude=1.0), 0.5) == pytest.approx(1.0)


def test_random_steer_profile():
    """The multisine random input: the RMS of a sine of the same amplitude over its period
    (16 / frequency), periodic, smooth, seeded, and over after ``cycles`` periods."""
    p = Profile(kind="random", amplitude=20.0, frequency=1.0, start=2.0, cycles=2.0, seed=4)
    tt = 2.0 + np.arange(0.0, 16.0, 0.01)
    u = np.array([profile_value(p, x) for x in tt])
    assert np.sqrt(np.mean(u ** 2)) == pytest.approx(20.0 / math.sqrt(2.0), rel=1e-9)
    assert profile_value(p, 3.3) == pytest.approx(profile_value(p, 3.3 + 16.0), abs=1e-9)
    assert np.max(np.abs(np.diff(u))) < 2 * math.pi * 1.0 * 20.0 * 0.01 * 4     # band-limited to 1 Hz
    assert profile_value(p, 2.0 + 32.5) == 0.0 and profile_value(p, 1.5) == 0.0
    other = Profile(kind="random", amplitude=20.0, frequency=1.0, start=2.0, seed=5)
    assert abs(profile_value(other, 3.3) - profile_value(p, 3.3)) > 1e-3


def test_an_array_of_profiles_is_their_sum():
    sine = {"kind": "sine", "amplitude": 10.0, "frequency": 0.5}
    step = {"kind": "step", "amplitude": 3.0, "start": 1.0}
    drv = create("driver", "open_loop", {"steer": [sine, step], "brake": step})
    t = 1.3
    expected = 10.0 * math.sin(2 * math.pi * 0.5 * t) + 3.0
    assert drv.update(t, _frame()).steering_wheel_angle == pytest.approx(math.radians(expected))
    assert drv.update(t, _frame()).brake_pressure == pytest.approx(3.0)
    with pytest.raises(ConfigError, match=r"steer\[1\]\.kind"):
        create("driver", "open_loop", {"steer": [sine, {"kind": "wobble"}]})
