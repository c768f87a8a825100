"""Wheel kinematics and slip on the ECU side: pure functions of arrays (4 wheels, fl fr rl rr).

Body frame x forward, y left; ``wheel_xy`` (4, 2) wheel centres from the CG [m]; ``steer``
(4,) road-wheel angles [rad]; speeds [m/s], angular speeds [rad/s]. The body motion (vx, vy,
yaw rate) may be arrays of shape (..., 1), a batch of states, for a (..., 4) result.
"""

from __future__ import annotations

import numpy as np

SLIP_EPSILON = 0.1  # m/s: eq 2.15's epsilon, the smallest denominator (a stopped wheel on a stopped car)


def slip_ratio(wheel_speed: np.ndarray, radius: np.ndarray, ground_speed: np.ndarray,
               epsilon: float = SLIP_EPSILON) -> np.ndarray:
    """Seed 002 eq 2.15: lambda = (r omega - V) / max(|r omega|, |V|, epsilon) [-].

    ``wheel_speed`` omega [rad/s], ``radius`` r [m], ``ground_speed`` V [m/s]: the wheel
    centre's speed along the wheel heading (:func:`wheel_ground_speed`). Bounded in [-1, 1]
    for forward motion: -1 is a locked wheel, +1 a wheel spinning on a stopped car.
    """
    circumferential = np.asarray(wheel_speed, dtype=float) * radius
    v = np.asarray(ground_speed, dtype=float)
    den = np.maximum(np.maximum(np.abs(circumferential), np.abs(v)), epsilon)
    return (circumferential - v) / den


def wheel_ground_speed(vx: float, vy: float, yaw_rate: float, steer: np.ndarray,
                       wheel_xy: np.ndarray) -> np.ndarray:
    """Speed of each wheel centre along its heading [m/s] for the body motion (vx, vy, r):
    (vx - r y_i) cos delta_i + (vy + r x_i) sin delta_i."""
    x, y = wheel_xy[:, 0], wheel_xy[:, 1]
    c, s = np.cos(steer), np.sin(steer)
    return (vx - yaw_rate * y) * c + (vy + yaw_rate * x) * s


def wheel_lateral_speed(vx: float, vy: float, yaw_rate: float, steer: np.ndarray,
                        wheel_xy: np.ndarray) -> np.ndarray:
    """Speed of each wheel centre across its heading [m/s] (+ to the wheel's left):
    -(vx - r y_i) sin delta_i + (vy + r x_i) cos delta_i."""
    x, y = wheel_xy[:, 0], wheel_xy[:, 1]
    c, s = np.cos(steer), np.sin(steer)
    return -(vx - yaw_rate * y) * s + (vy + yaw_rate * x) * c


def cg_speed_from_wheels(ground_speed: np.ndarray, vy: float, yaw_rate: float, steer: np.ndarray,
                         wheel_xy: np.ndarray) -> np.ndarray:
    """The inverse of :func:`wheel_ground_speed`: the CG's vx [m/s] each wheel's ground speed
    implies, for the lateral velocity ``vy`` and yaw rate (4 estimates of one vx)."""
    x, y = wheel_xy[:, 0], wheel_xy[:, 1]
    c, s = np.cos(steer), np.sin(steer)
    return (np.asarray(ground_speed, dtype=float) - (vy + yaw_rate * x) * s) / c + yaw_rate * y
