"""The wheel-slip metrics of launches and stops (vehsim.metrics.peak_slip, traction_efficiency;
manoeuvre kind ``launch``) and the ``production_drive`` sensor preset.

Known answers: the peak slip of constructed signals (signed per wheel, counted from the given
time); the traction efficiency of constant forces (sum |Fx| / sum mu Fz over the chosen
wheels, exactly); a launch run's time to 50 km/h against the speed channel's own crossing
(linear interpolation, 1e-9 s); the preset's wheel-speed quantum 2 pi / (16384 x 1 ms).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vehsim
from vehsim import metrics as mx
from vehsim.paths import SCENARIOS_DIR
from vehsim.sensors import load_sensor_spec


def test_peak_slip_signed_per_wheel_after_the_settling_time():
    t = np.linspace(0.0, 2.0, 201)
    kappa = np.zeros((t.size, 4))
    kappa[:, 0] = np.where(t < 0.3, 5.0, 0.1)        # the launch's unbounded first moments
    kappa[:, 1] = -0.2 * np.sin(np.pi * t)
    kappa[:, 2] = 0.05
    kappa[150, 3] = np.nan
    out = mx.peak_slip(t, kappa, 0.3)
    assert out["peak_slip"]["value"] == pytest.approx(0.2, abs=1e-3)
    assert out["peak_slip_fl"]["value"] == pytest.approx(0.1)
    assert out["peak_slip_fr"]["value"] == pytest.approx(-0.2, abs=1e-3)
    assert out["peak_slip_rl"]["value"] == pytest.approx(0.05)


def test_traction_efficiency_of_constant_forces():
    t = np.linspace(0.0, 1.0, 11)
    fx = np.tile([300.0, 300.0, 0.0, 0.0], (t.size, 1))
    fz = np.tile([4000.0, 4000.0, 3000.0, 3000.0], (t.size, 1))
    mu = np.full((t.size, 4), 0.1)
    front = np.array([True, True, False, False])
    e = mx.traction_efficiency(t, fx, fz, mu, front, 0.0, 1.0)["value"]
    assert e == pytest.approx(600.0 / 800.0, rel=1e-12)
    assert mx.traction_efficiency(t, fx, fz, mu, np.ones(4, bool), 0.0, 1.0)["value"] == pytest.approx(600.0 / 1400.0)


def test_launch_metrics_of_a_run():
    sc = vehsim.load_scenario(SCENARIOS_DIR / "launch_ice.toml", **{
        "road": "dry_asphalt", "duration": 5.0, "output.rrd": False})
    res = vehsim.run(sc)
    m = res.metrics["metrics"]
    t, v = res["t"], res["speed"]
    t0 = m["t_start"]["value"]
    assert 0.0 <= t0 <= 0.011           # the first recorded positive demand (the driver runs at 100 Hz)
    crossing = mx.first_crossing(t, v, 50.0 / 3.6, t_from=t0) - t0
    assert m["time_to_target_speed"]["value"] == pytest.approx(crossing, abs=1e-9)
    assert 0.0 < m["distance_to_target_speed"]["value"] < 0.5 * (50 / 3.6) * crossing * 1.01
    assert res.metrics["manoeuvre"]["reached_target_speed"] is True
    # 1600 N m on dry does not slip the wheels: slip small, efficiency = a / (mu g) of the driven wheels
    assert m["peak_slip"]["value"] < 0.05
    assert 0.2 < m["traction_efficiency"]["value"] < 0.45


def test_production_drive_preset():
    spec = load_sensor_spec({"preset": "production_drive"})
    ws = spec.wheel_speed
    assert (ws.rate_hz, ws.counts_per_rev, ws.latency) == (1000.0, 16384, 0.001)
    assert 2 * math.pi / (ws.counts_per_rev / ws.rate_hz) == pytest.approx(0.3835, abs=1e-4)
    assert spec.motor_torque.rate_hz == 1000.0
    assert spec.accel.rate_hz == load_sensor_spec({"preset": "production"}).accel.rate_hz
