"""The tyre-force EKF (seed 004) on data from its own model, where the answer is known exactly.

A "true" single-track car with axle stiffnesses 15 % below the ECU tyre's data sheet is
driven by a sine steer at 20 m/s; its exact wheel speeds, yaw rate, lateral and longitudinal
specific force (with the roll and pitch the ECU's gradients imply) are fed to the plug-in.
From the data-sheet prior the joint estimate must find the true stiffnesses (within 1 %;
measured 0.01 %) and the sideslip (within 0.005 deg RMS; measured < 1e-4); with the seed's
published process noise the stiffnesses (measured 11-13 % off, sideslip 0.11 deg RMS)
stay near the prior (the reason the bundled stack tunes Q_r). The open-loop longitudinal
force is the wheel equation solved exactly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.common.planar import PlanarParams
from controllers.estimators.state.ekf_tyre_forces import EkfTyreForces
from controllers.estimators.state.estimation_model import (BETA, CF, CR, N_STATE, EstimationModel, measurement,
                                                           transition)
from vehsim.calibration import MagicFormulaTyre, calibration_of, load_vehicle, resolve_tyre
from vehsim.ecu_api import GRAVITY, NO_INPUTS, PluginContext, SensorFrame

DT = 0.01
SPEED = 20.0


@pytest.fixture(scope="module")
def cal():
    vehicle = load_vehicle("evoque_ev")
    return calibration_of(vehicle, MagicFormulaTyre.from_tir(resolve_tyre(vehicle.wheel.tyre, vehicle.source)))


def _truth(cal, seconds=30.0, scale=0.85):
    """States and sensor frames of the true car (module docstring)."""
    model = EstimationModel.from_calibration("single_track", cal)
    planar = PlanarParams.from_calibration(cal)
    c = np.asarray(cal.tyre.cornering_stiffness)
    x = np.zeros(N_STATE)
    x[CF], x[CR] = scale * (c[0] + c[1]), scale * (c[2] + c[3])
    states, frames = [], []
    for k in range(int(seconds / DT)):
        t = k * DT
        delta = math.radians(1.5) * math.sin(2 * math.pi * 0.4 * t) + math.radians(0.5) * math.sin(2 * math.pi * 1.1 * t)
        u = np.array([delta, SPEED, 0.0, 0.0, 0.0, 0.0, 1.0])
        x = transition(x, u, model, DT)
        z = measurement(x, u, model)
        ay, ax = z[5], -x[0] * SPEED * x[BETA]          # constant speed: ax = -r vy
        frames.append(SensorFrame(
            t=t, accel=np.array([ax * (1 - GRAVITY * planar.pitch_gradient), ay * (1 + GRAVITY * planar.roll_gradient),
                                 GRAVITY]),
            gyro=np.array([0.0, 0.0, z[4]]), wheel_speed=z[:4] / planar.radius, wheel_accel=np.zeros(4),
            steer=np.array([delta, delta, 0.0, 0.0]), steering_wheel_angle=0.0, motor_torque=np.zeros(4),
            brake_pressure=np.zeros(4)))
        states.append(x.copy())
    return np.array(states), frames


def _estimate(cal, frames, **options):
    est = EkfTyreForces(EkfTyreForces.Options(**options))
    est.reset(PluginContext(cal, DT, 1, id="ekf"))
    return [est.update(f.t, f, NO_INPUTS, None) for f in frames]


TUNED = {"q_yaw_rate": 1e-4, "stiffness_walk": 0.2}    # scenarios/stacks/tyre_forces.toml


def test_finds_the_true_stiffnesses_and_sideslip(cal):
    states, frames = _truth(cal)
    out = _estimate(cal, frames, **TUNED)
    half = len(out) // 2
    for slot, name in ((CF, "c_front"), (CR, "c_rear")):
        est = np.mean([o[name] for o in out[half:]])
        assert est == pytest.approx(states[-1, slot], rel=0.01)
    beta_err = np.array([o["beta"] for o in out[half:]]) - states[half:, BETA]
    assert math.degrees(np.sqrt(np.mean(beta_err ** 2))) < 0.005
    fy = np.array([o["fy_front"] + o["fy_rear"] for o in out[half:]])
    true_fy = np.array([f.accel[1] for f in frames[half:]]) / (1 + GRAVITY * PlanarParams.from_calibration(cal).roll_gradient)
    assert np.sqrt(np.mean((fy / cal.vehicle.mass.total - true_fy) ** 2)) < 0.02   # m/s^2


def test_with_the_seeds_process_noise_the_stiffnesses_stay_near_the_prior(cal):
    states, frames = _truth(cal)
    out = _estimate(cal, frames)
    half = len(out) // 2
    for slot, name in ((CF, "c_front"), (CR, "c_rear")):
        ratio = np.mean([o[name] for o in out[half:]]) / states[-1, slot]
        assert ratio > 1.05, (name, ratio)          # truth 0.85 x prior: not found (measured 1.11-1.13)


def test_longitudinal_force_is_the_wheel_equation(cal):
    planar = PlanarParams.from_calibration(cal)
    frame = SensorFrame(t=0.0, accel=np.array([0.0, 0.0, GRAVITY]), gyro=np.zeros(3),
                        wheel_speed=np.full(4, SPEED / 0.343), wheel_accel=np.array([2.0, 2.0, 5.0, -3.0]),
                        steer=np.zeros(4), steering_wheel_angle=0.0, motor_torque=np.array([0.0, 0.0, 600.0, 600.0]),
                        brake_pressure=np.array([5.0, 5.0, 5.0, 0.0]))
    out = _estimate(cal, [frame], rolling_resistance=False)[0]
    gains = np.asarray(cal.vehicle.brake.gains)
    expected = (frame.motor_torque - gains * frame.brake_pressure - planar.wheel_inertia * frame.wheel_accel) / 0.343
    assert np.allclose(out["fx"], expected, rtol=1e-12)
    assert gains[0] == 36.3 and gains[2] == 9.2          # seed 004 Table I, through the ECU's vehicle file


def test_below_the_minimum_speed_the_stiffnesses_hold(cal):
    _, frames = _truth(cal, seconds=2.0)
    slow = [SensorFrame(**{**f.__dict__, "wheel_speed": f.wheel_speed * 0.1, "_values": None}) for f in frames]
    out = _estimate(cal, slow, **TUNED)
    prior = float(np.sum(cal.tyre.cornering_stiffness[:2]))
    assert all(o["c_front"] == pytest.approx(prior) for o in out)
