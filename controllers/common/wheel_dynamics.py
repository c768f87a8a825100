"""The ECU's nominal model of one wheel carrying its share of the car: the spin dynamics the
slip estimator, MFC and MTTE are built on (seed 002 eqs 2.16-2.20). Pure functions of arrays
(4 wheels, fl fr rl rr); SI units.

Each wheel is the quarter vehicle of the slip-control literature (Hori 2004, Fujii & Fujimoto
2007, Yin et al. 2009)::

    J omega_dot = T - r F_d          wheel spin: wheel torque T [N m], tyre force F_d [N]
    M V_dot     = F_d                the mass M [kg] the wheel accelerates, V its speed [m/s]

On a full car the mass a wheel drives is not given. With every tyre adhering the car
accelerates as one body, so each wheel pushes the share of the mass its torque is of the total:
``equivalent_mass`` M_i = m |T_i| / sum |T_j| (m/2 on each driven wheel of a front-drive car, m/4
with four equal torques), and m/4 when no wheel carries torque. A wheel with a small share is
floored at ``min_share`` of m: an undriven wheel still carries itself, and the floor keeps the
estimators' 1 / M finite.

In adhesion r omega_dot = V_dot, so the wheel feels the whole inertia J + r^2 M
(``adhesion_inertia``); a spinning tyre decouples the mass and the wheel feels J alone: the
drop of the "inertia seen by the wheel" that MFC (eq 2.17) detects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_MASS_SHARE = 0.05   # of the car's mass: an undriven wheel's floor


@dataclass(frozen=True)
class NominalWheel:
    """The ECU's wheel data from its calibration: spin inertia J [kg m^2] (wheel + rotor),
    rolling radius r (4,) [m], the car's mass m [kg], brake gains (4,) [N m/bar]."""

    inertia: float
    radius: np.ndarray
    mass: float
    brake_gain: np.ndarray

    @classmethod
    def from_calibration(cls, cal) -> NominalWheel:
        v = cal.vehicle
        gain = np.array([v.brake.gain_front] * 2 + [v.brake.gain_rear] * 2, float)
        return cls(float(v.wheel.spin_inertia), np.asarray(cal.tyre.rolling_radius, float).copy(),
                   float(v.mass.total), gain)


def wheel_torque(motor_torque: np.ndarray, brake_pressure: np.ndarray, wheel_speed: np.ndarray,
                 brake_gain: np.ndarray) -> np.ndarray:
    """The torque driving each wheel's spin [N m] (4,): motor torque minus the friction brake
    k p (pressures below 0 count as 0), the brake acting against the spin."""
    spin = np.where(np.asarray(wheel_speed) < 0.0, -1.0, 1.0)
    return np.asarray(motor_torque, float) - brake_gain * np.maximum(brake_pressure, 0.0) * spin


def equivalent_mass(torque: np.ndarray, mass: float, min_share: float = MIN_MASS_SHARE) -> np.ndarray:
    """M_i [kg] (4,): the share of the car's mass ``mass`` each wheel accelerates, by its share
    of the total |torque| (module notes); m / 4 each when no wheel carries torque."""
    q = np.abs(np.asarray(torque, float))
    total = q.sum()
    share = q / total if total > 1e-9 else np.full(4, 0.25)
    return mass * np.maximum(share, min_share)


def adhesion_inertia(inertia: float, radius: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """J + r^2 M [kg m^2]: the inertia a wheel feels while its tyre adheres (eq 2.17 with
    lambda = 0, written as a rotational inertia)."""
    return inertia + np.asarray(radius) ** 2 * np.asarray(mass)


def friction_force(torque: np.ndarray, wheel_accel: np.ndarray, inertia: float,
                   radius: np.ndarray) -> np.ndarray:
    """Seed 002 eq 2.18: F_d = T / r - J V_w_dot / r^2 = (T - J omega_dot) / r [N], the tyre
    force the wheel's spin balance implies."""
    return (np.asarray(torque, float) - inertia * np.asarray(wheel_accel, float)) / radius
