"""What the speed estimators share: the wheel speeds referred to the CG, the body's longitudinal
acceleration from a pitching accelerometer, and the slip each wheel's torques imply.

All from the ECU's calibration (:class:`WheelModel`) and the sensor frame; pure functions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.common.planar import PlanarParams, longitudinal_acceleration, wheel_loads
from controllers.common.wheel import cg_speed_from_wheels
from vehsim.ecu_api import GRAVITY, Calibration, SensorFrame


@dataclass(frozen=True, eq=False)
class WheelModel:
    """The calibration the speed estimators use: the planar parameters (wheel positions, the
    tyre's effective radii at the static loads, wheel inertia, pitch gradient), the brake
    gains [N m/bar] (4,) and the tyres' slip stiffness per unit load [1] (4,), C_kappa / Fz at
    the static loads (Magic Formula: nearly proportional to the load)."""

    planar: PlanarParams
    brake_gain: np.ndarray
    stiffness_per_load: np.ndarray

    @classmethod
    def from_calibration(cls, cal: Calibration) -> WheelModel:
        loads = cal.vehicle.static_wheel_loads
        return cls(PlanarParams.from_calibration(cal), np.asarray(cal.vehicle.brake.gains, float),
                   np.asarray(cal.tyre.slip_stiffness, float) / loads)

    @property
    def radius(self) -> np.ndarray:
        return self.planar.radius


def cg_speeds(frame: SensorFrame, model: WheelModel, radius_scale: float = 1.0) -> np.ndarray:
    """The CG forward speed [m/s] each wheel implies if it rolls freely (4,): its measured
    speed times its radius, with the yaw-rate and steer kinematics removed (vy taken as 0:
    a sideslip of beta changes the front wheels' result by about lf r beta sin(delta))."""
    ground = frame.wheel_speed * model.radius * radius_scale
    return cg_speed_from_wheels(ground, 0.0, frame.yaw_rate, frame.steer, model.planar.wheel_xy)


def body_acceleration(frame: SensorFrame, model: WheelModel, pitch_compensation: bool = True) -> float:
    """Longitudinal acceleration a_x [m/s^2] from the accelerometer; with
    ``pitch_compensation`` the gravity component of the body's quasi-static pitch is removed
    (:func:`controllers.common.planar.longitudinal_acceleration`)."""
    if not pitch_compensation:
        return frame.ax
    return longitudinal_acceleration(frame.ax, model.planar.pitch_gradient)


def expected_slip(frame: SensorFrame, model: WheelModel, ax: float) -> np.ndarray:
    """The longitudinal slip [-] (4,) each wheel's torques imply in the tyre's linear range:
    Fx = (T_motor - T_brake - Iw omega_dot) / R (seed 000 eq 4 solved for Fx; T_brake = gain x
    pressure against the spin), the loads of eq 5 at ``ax`` and the measured ay, and
    kappa = Fx / (C_kappa / Fz x Fz). Exact for small slip on any road (the slip stiffness
    does not depend on mu); it underestimates the slip near the friction limit."""
    p = model.planar
    brake = model.brake_gain * np.maximum(frame.brake_pressure, 0.0) * np.sign(frame.wheel_speed)
    fx = (frame.motor_torque - brake - p.wheel_inertia * frame.wheel_accel) / p.radius
    fz = np.maximum(wheel_loads(ax, frame.ay, p), 0.05 * p.m * GRAVITY / 4)   # a wheel lifting off
    return fx / (model.stiffness_per_load * fz)
