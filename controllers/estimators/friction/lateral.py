"""The lateral velocity the friction estimators use when no sideslip estimator feeds them.

The slip angles of the combined measurement model (seed 000 eq 13) need the CG's lateral
velocity vy, which no sensor measures. Without a ``vy`` input (the sideslip of an estimator
such as the EKF of seed 004), the friction estimators keep their own estimate, a
complementary filter of two imperfect sources:

* the kinematics, vy_dot = a_y - r v_x: exact but integrating the accelerometer's bias and
  the roll's gravity component, so it drifts (high frequencies are taken from it);
* the rear axle in quasi-steady state: its lateral force m a_y l_f / l (the moment balance
  about the front axle, yaw acceleration neglected) on the calibration's linear cornering
  stiffness C_r gives the rear slip angle and vy = l_r r - v_x m a_y l_f / (l C_r): no drift,
  but too small a slip angle when the rear tyres near their limit (low frequencies).

    vy+ = vy + T (a_y - r v_x) + T (vy_axle - vy) / tau

with the crossover time constant ``tau`` [s]. Pure function of (state, measurements, params).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vehsim.ecu_api import Calibration


@dataclass(frozen=True)
class RearAxle:
    """lf, lr [m], m [kg] and the rear axle's cornering stiffness [N/rad] (two tyres)."""

    lf: float
    lr: float
    m: float
    cornering_stiffness: float

    @classmethod
    def from_calibration(cls, cal: Calibration) -> RearAxle:
        v = cal.vehicle
        return cls(v.mass.cg_to_front_axle, v.mass.cg_to_rear_axle, v.mass.total,
                   float(np.sum(cal.tyre.cornering_stiffness[2:])))


def axle_lateral_velocity(vx: float, ay: float, yaw_rate: float, axle: RearAxle) -> float:
    """vy [m/s] of the rear axle in quasi-steady state on its linear cornering stiffness."""
    l = axle.lf + axle.lr
    return axle.lr * yaw_rate - vx * axle.m * ay * axle.lf / (l * axle.cornering_stiffness)


def lateral_velocity_step(vy: float, vx: float, ay: float, yaw_rate: float, period: float, tau: float,
                          axle: RearAxle) -> float:
    """One step of the complementary filter (module docstring) [m/s]."""
    target = axle_lateral_velocity(vx, ay, yaw_rate, axle)
    return vy + period * (ay - yaw_rate * vx) + period * (target - vy) / tau
