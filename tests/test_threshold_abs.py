"""The threshold ABS (controllers/traction/threshold_abs.py) against the independent braking
model of tests/test_slip_control.py (four wheels on one mass, Magic-Formula-like tyre with peak
mu at slip 0.12 mu, brake lag 0.05 s, motor lag 0.01 s, regenerative limit; its docstring).

References and tolerances (measured values in brackets):

* Options: an out-of-range rate (above 1 kHz), +A not above +a, an unknown reference are
  ConfigErrors naming the field.
* Reference speed, known answers at 200 Hz: with every wheel below it, v_ref falls by
  (|a_x| + reference_margin) T per cycle (a_x the pitch-compensated accelerometer; 1e-9); a
  wheel faster than v_ref takes it up at once; ``reference = "input"`` is the bound vx.
* Braking from 100 km/h with 150 bar and -150 N m of regeneration per wheel, mu 1 and mu 0.3:
  the phases move only along the Bosch cycle's edges (1-2, 2-1, 2-3, 3-4, 4-3, 4-5, 4-7, 4-8,
  5-6, 6-7, 7-8, 7-1, 8-4, and to 0 below the cut-out speed), every phase 1-8 is visited, and
  the wheels cycle: at least 10 dumps per wheel [34-35 on mu 1, 123-145 on mu 0.3]. After the
  first cycle (first phase 8) no wheel's true slip falls below -0.4 while V > 5 m/s [-0.22,
  -0.31]. Stopping distance within 12 % (mu 1) [7.2 %] and 22 % (mu 0.3) [15.5 %] of the ideal
  (v0^2 - v^2) / (2 mu g), and below 0.85 of the locked (uncontrolled) wheels' (1.45 and 1.62
  of ideal) [0.74, 0.72]: the classic cycle's price against slip_control's 2.7 % and 5.6 %
  (tests/test_slip_control.py).
* Regeneration is blended out where ABS acts: the motor command is exactly the upstream's
  -150 N m in phases 0-1 and exactly 0 in phases 2-8.
* Valves: the command never exceeds the driver's pressure, and while ABS acts (phases 2-8 at
  both ends of a cycle) the wheel pressure rises by at most build_rate x T = 5 bar per 5 ms
  cycle (1e-6) [5.00].
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import plugin_context
from controllers.common.planar import pitch_gradient
from controllers.traction.threshold_abs import ThresholdAbs, ThresholdAbsOptions
from test_slip_control import PassThrough, ideal_distance, simulate
from vehsim.config import from_mapping
from vehsim.ecu_api import ActuatorCommand, ConfigError, Inputs, SensorFrame

G = 9.81
CYCLE = {(1, 2), (2, 1), (2, 3), (3, 4), (4, 3), (4, 5), (4, 7), (4, 8), (5, 6), (6, 7), (7, 8), (7, 1), (8, 4)}


def _plugin(options=ThresholdAbsOptions()):
    p = ThresholdAbs(options)
    p.reset(plugin_context("seed000_ev", period=1.0 / options.rate_hz))
    return p


@pytest.mark.parametrize("values, field", [({"rate_hz": 2000.0}, "rate_hz"),
                                           ({"high_accel_threshold": 5.0}, "high_accel_threshold"),
                                           ({"reference": "gps"}, "reference"),
                                           ({"dump_rate": 0.0}, "dump_rate")])
def test_bad_options_name_the_field(values, field):
    with pytest.raises(ConfigError) as err:
        from_mapping(ThresholdAbsOptions, values, "scenario.toml", "controllers[1].options")
    assert err.value.field == f"controllers[1].options.{field}"


def _frame(rim_speed, ax):
    radius = np.asarray(plugin_context().calibration.tyre.rolling_radius)
    return SensorFrame(t=0.0, accel=np.array([ax, 0.0, G]), gyro=np.zeros(3),
                       wheel_speed=np.asarray(rim_speed, float) / radius, wheel_accel=np.zeros(4), steer=np.zeros(4),
                       steering_wheel_angle=0.0, motor_torque=np.zeros(4), brake_pressure=np.zeros(4))


def test_reference_speed_known_answers():
    o = ThresholdAbsOptions()
    p = _plugin(o)
    up = ActuatorCommand(torque=np.zeros(4), brake_pressure=np.zeros(4))
    no_inputs = Inputs(np.zeros(0), {})
    _, log = p.update(0.0, _frame([20.0] * 4, 0.0), no_inputs, up, None)
    assert log["reference_speed"] == pytest.approx(20.0, abs=1e-9)
    a_x = -5.0
    specific = a_x * (1.0 - G * pitch_gradient(plugin_context().calibration))   # what a pitched IMU reads
    for n in range(1, 11):
        _, log = p.update(0.0, _frame([15.0, 15.5, 14.0, 15.0], specific), no_inputs, up, None)
        assert log["reference_speed"] == pytest.approx(20.0 - n * (5.0 + o.reference_margin) * 0.005, abs=1e-9)
    _, log = p.update(0.0, _frame([19.9, 15.0, 15.0, 15.0], specific), no_inputs, up, None)
    assert log["reference_speed"] == pytest.approx(19.9, abs=1e-9)
    q = _plugin(ThresholdAbsOptions(reference="input"))
    _, log = q.update(0.0, _frame([15.0] * 4, specific), Inputs(np.array([17.5]), {"vx": 0}), up, None)
    assert log["reference_speed"] == 17.5 and log["slip"] == pytest.approx(1.0 - 15.0 / 17.5)


@pytest.mark.parametrize("mu, tolerance", [(1.0, 0.12), (0.3, 0.22)])
def test_abs_cycles_without_locking_and_stops_near_ideal(mu, tolerance):
    o = ThresholdAbsOptions()
    run, distance = simulate(_plugin(o), mu, period=1.0 / o.rate_hz, torque=-150.0)
    _, locked = simulate(PassThrough(), mu, period=1.0 / o.rate_hz, torque=-150.0, t_end=20.0)
    phase = run["signals"]["phase"].astype(int)
    edges = {(a, b) for w in range(4) for a, b in zip(phase[:-1, w], phase[1:, w]) if a != b}
    assert {e for e in edges if e[1] != 0} <= CYCLE, edges - CYCLE
    assert set(np.unique(phase)) >= set(range(1, 9))
    dumps = [sum(1 for a, b in zip(phase[:-1, w], phase[1:, w]) if b in (3, 8) and a != b) for w in range(4)]
    assert min(dumps) >= 10, dumps
    first_cycle = np.argmax(np.any(phase == 8, axis=1))
    after = (np.arange(len(run["t"])) > first_cycle) & (run["v"] > 5.0)
    assert run["kappa"][after].min() > -0.4, run["kappa"][after].min()
    assert distance < (1.0 + tolerance) * ideal_distance(mu), distance / ideal_distance(mu)
    assert distance < 0.85 * locked, (distance, locked)
    # regeneration blended out where ABS acts, the upstream's elsewhere
    np.testing.assert_array_equal(run["cmd_torque"], np.where(phase >= 2, 0.0, -150.0))
    # valves: never above the driver, builds at most at the build rate while ABS acts
    assert np.all(run["cmd_pressure"] <= 150.0)
    rise = np.diff(run["pressure"], axis=0)[(phase[1:] >= 2) & (phase[:-1] >= 2)]
    assert rise.max() <= o.build_rate / o.rate_hz + 1e-6, rise.max()
