"""The ECU's model of an in-wheel motor: its torque envelope and its lag, from the calibration.

The same envelope as the plant's (``vehsim.actuators.motor_envelope``, tested equal): a
positive demand motors a wheel rolling forwards with the motoring limits, anything else uses
the regenerative ones; each limit is the lesser of the peak torque (times the gear ratio) and
power / wheel speed; regenerative braking fades linearly to zero below the fade speed and is
zero at standstill. The lag is the first-order one of seed 000 eq 9 (for a second-order motor,
seed 001 eq 10, its first-order equivalent tau = 2 zeta / wn: the same delay at low
frequency).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class MotorModel:
    """At the wheel: peak motoring / regenerative torque [N m], power [W], the regenerative fade
    speed [rad/s] and the lag's time constant [s]."""

    max_torque: float
    max_power: float
    regen_torque: float
    regen_power: float
    fade_speed: float
    time_constant: float

    @classmethod
    def from_calibration(cls, cal) -> MotorModel:
        m, v = cal.vehicle.motor, cal.vehicle
        tau = m.time_constant if m.order == 1 else 2.0 * m.damping_ratio / m.natural_frequency
        return cls(m.max_torque * m.gear_ratio, m.max_power, m.regen_torque * m.gear_ratio, m.regen_power,
                   m.regen_fade_speed / v.wheel.rolling_radius, tau)


def torque_envelope(torque: float, wheel_speed: float, p: MotorModel) -> float:
    """The torque [N m] the motor can deliver of a demand ``torque`` at ``wheel_speed`` [rad/s]."""
    w = abs(wheel_speed)
    if torque >= 0.0 and wheel_speed >= 0.0:
        limit = p.max_torque if w * p.max_torque <= p.max_power else p.max_power / w
    else:
        limit = p.regen_torque if w * p.regen_torque <= p.regen_power else p.regen_power / w
        if torque < 0.0:
            if wheel_speed <= 0.0:
                limit = 0.0
            elif wheel_speed < p.fade_speed:
                limit *= wheel_speed / p.fade_speed
    return min(max(torque, -limit), limit)


def lag_factor(time_constant: float, period: float) -> float:
    """The first-order lag's discrete pole exp(-T / tau) over ``period`` T [s]."""
    return math.exp(-period / time_constant) if time_constant > 0.0 else 0.0
