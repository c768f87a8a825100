"""The ECU's motor model and the motor fault-factor estimator (seed 003's eta_i).

References and tolerances:

* the ECU's torque envelope equals the plant's (vehsim.actuators.motor_envelope) exactly on
  random demands and wheel speeds, motoring, regenerating, fading and reversing;
* on synthetic frames (healthy first-order motors, the plant's lag, 2 N m of noise) a step
  fault of motor rr to 0.3 at 4 s is flagged within 50 ms and the estimate settles within
  0.03 of 0.3 after 0.5 s, while the healthy wheels stay within 0.03 of 1 and unflagged;
  with no torque asked the estimate holds (eta is not observable at zero torque).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import plugin_context
from controllers.common.motor import MotorModel, torque_envelope
from controllers.estimators.faults.motor_fault import MotorFaultEstimator, MotorFaultOptions
from vehsim.actuators import motor_envelope, pack_motor
from vehsim.ecu_api import ActuatorCommand, NO_INPUTS, SensorFrame


def test_the_ecu_envelope_equals_the_plants():
    ctx = plugin_context("seed003_ev")
    ecu = MotorModel.from_calibration(ctx.calibration)
    plant = pack_motor(ctx.vehicle, 0.001)
    rng = np.random.default_rng(0)
    for torque, speed in zip(rng.uniform(-900, 900, 3000), rng.uniform(-20, 150, 3000)):
        assert torque_envelope(torque, speed, ecu) == motor_envelope(torque, speed, plant)


def _run(eta_rr_after: float, command: float, t_fault: float = 4.0, seconds: float = 5.0, seed: int = 0):
    ctx = plugin_context("seed003_ev", period=0.01)
    est = MotorFaultEstimator(MotorFaultOptions(command_delay=0.0, report_delay=0.0))   # the frames have none
    est.reset(ctx)
    tau = ctx.vehicle.motor.time_constant
    a = np.exp(-0.01 / tau)
    rng = np.random.default_rng(seed)
    delivered, log = np.zeros(4), []
    cmd = ActuatorCommand(torque=np.full(4, command))
    for k in range(int(seconds / 0.01)):
        t = k * 0.01
        eta = np.array([1.0, 1.0, 1.0, eta_rr_after if t >= t_fault else 1.0])
        delivered = a * delivered + (1 - a) * cmd.torque
        frame = SensorFrame(t=t, accel=np.array([0.0, 0.0, 9.81]), gyro=np.zeros(3), wheel_speed=np.full(4, 60.0),
                            wheel_accel=np.zeros(4), steer=np.zeros(4), steering_wheel_angle=0.0,
                            motor_torque=eta * delivered + rng.normal(0, 2.0, 4), brake_pressure=np.zeros(4))
        log.append((t, est.update(t, frame, NO_INPUTS, cmd)))
    return log


def test_a_step_fault_is_detected_quickly_and_the_factor_estimated():
    log = _run(0.3, 150.0)
    first = next(t for t, out in log if out["faulty"][3] == 1.0)
    assert 4.0 <= first <= 4.05
    final = log[-1][1]
    assert final["eta"][3] == pytest.approx(0.3, abs=0.03)
    np.testing.assert_allclose(final["eta"][:3], 1.0, atol=0.03)
    assert np.all(final["faulty"][:3] == 0.0)
    assert final["detection_time"] == pytest.approx(first)


def test_without_torque_the_estimate_holds():
    log = _run(0.0, 0.0)
    assert all(np.all(out["eta"] == 1.0) and np.all(out["faulty"] == 0.0) for _, out in log)


def test_the_oracle_gives_the_scenarios_schedule_only_when_told():
    # Reference: scenarios/dlc_mu0p3_faults_m2m3.toml's [[faults]] (M2 0.5 and M3 0.3 from 3 s).
    # Told ([ecu] oracle_faults = true) the calibration carries them and the oracle plug-in
    # gives them at their times; not told, the ECU knows no schedule (DESIGN rule: the ECU
    # does not read the scenario's faults).
    import vehsim
    from controllers.estimators.faults.motor_fault import MotorFaultOracle
    from vehsim.ecu_api import PluginContext
    from vehsim.paths import SCENARIOS_DIR

    told = vehsim.load_scenario(SCENARIOS_DIR / "dlc_mu0p3_faults_m2m3.toml", **{"ecu.oracle_faults": True})
    assert vehsim.load_scenario(SCENARIOS_DIR / "dlc_mu0p3_faults_m2m3.toml").calibration.motor_faults == ()
    oracle = MotorFaultOracle()
    oracle.reset(PluginContext(told.calibration, 0.01, 0, None, "oracle"))
    np.testing.assert_array_equal(oracle.update(2.99, None, NO_INPUTS, None)["eta"], [1, 1, 1, 1])
    np.testing.assert_array_equal(oracle.update(3.0, None, NO_INPUTS, None)["eta"], [1, 0.5, 0.3, 1])
