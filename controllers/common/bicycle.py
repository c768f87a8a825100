"""The linear single-track (bicycle) model as pure functions of its parameters.

States [vy, r] (lateral velocity [m/s], yaw rate [rad/s]), input front road-wheel angle delta
[rad]; axle cornering stiffnesses C_f, C_r [N/rad] (positive magnitudes, two tyres each) and,
optionally, the tyres' pneumatic trails t_f, t_r [m] (aligning moment Mz = -t Fy):

    m (dvy/dt + vx r) = Fyf + Fyr,    Iz dr/dt = (lf - t_f) Fyf - (lr + t_r) Fyr,
    Fyf = C_f (delta - (vy + lf r)/vx),   Fyr = -C_r (vy - lr r)/vx.

Steady state: r/delta = vx / (L + K vx^2) with the understeer gradient
K = (m / L') ((lr + t_r) / C_f - (lf - t_f) / C_r) [rad s^2/m], L' = L - t_f + t_r (Gillespie,
Fundamentals of Vehicle Dynamics, ch. 6). Defined once here (ECU side): the ECU builds it from
its calibration (:meth:`BicycleModel.from_calibration`), the plant's references and metrics
from the plant's tyre (``vehsim.linear.bicycle_model``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehsim.ecu_api import Calibration, VehicleSpec


@dataclass(frozen=True)
class BicycleModel:
    """Parameters of the bicycle model (SI); see the module docstring for the equations."""

    mass: float            # kg
    yaw_inertia: float     # kg m^2
    lf: float              # m
    lr: float              # m
    c_front: float         # N/rad, axle
    c_rear: float          # N/rad, axle
    trail_front: float = 0.0  # m, pneumatic trail at zero slip
    trail_rear: float = 0.0   # m

    @classmethod
    def from_axles(cls, vehicle: VehicleSpec, c_wheel, trails=(0.0, 0.0)) -> BicycleModel:
        """From per-wheel cornering stiffnesses ``c_wheel`` (4,) [N/rad] (summed per axle) and
        the front and rear pneumatic trails [m]."""
        c = np.asarray(c_wheel, dtype=float)
        return cls(vehicle.mass.total, vehicle.mass.yaw_inertia, vehicle.mass.cg_to_front_axle,
                   vehicle.mass.cg_to_rear_axle, float(c[0] + c[1]), float(c[2] + c[3]),
                   float(trails[0]), float(trails[1]))

    @classmethod
    def from_calibration(cls, cal: Calibration, aligning: bool = False) -> BicycleModel:
        """The ECU's bicycle model: its vehicle data and its tyre's data-sheet stiffnesses
        (``aligning``: with the pneumatic trails)."""
        trails = (cal.tyre.pneumatic_trail[0], cal.tyre.pneumatic_trail[2]) if aligning else (0.0, 0.0)
        return cls.from_axles(cal.vehicle, cal.tyre.cornering_stiffness, trails)

    @property
    def wheelbase(self) -> float:
        return self.lf + self.lr

    @property
    def understeer_gradient(self) -> float:
        """K [rad/(m/s^2)]: steer needed per lateral acceleration beyond the Ackermann angle."""
        lf, lr = self.lf - self.trail_front, self.lr + self.trail_rear
        return self.mass / (lf + lr) * (lr / self.c_front - lf / self.c_rear)

    @property
    def characteristic_speed(self) -> float:
        """sqrt(L/K) [m/s] (understeer: speed of maximum yaw gain); NaN when K <= 0."""
        k = self.understeer_gradient
        return math.sqrt(self.wheelbase / k) if k > 0 else math.nan

    @property
    def critical_speed(self) -> float:
        """sqrt(-L/K) [m/s] (oversteer: the speed at which the car becomes unstable); NaN when K >= 0."""
        k = self.understeer_gradient
        return math.sqrt(-self.wheelbase / k) if k < 0 else math.nan

    def yaw_rate_gain(self, vx: float) -> float:
        """Steady-state r / delta [1/s] at speed vx [m/s]."""
        return vx / (self.wheelbase + self.understeer_gradient * vx * vx)

    def zero_sideslip_rear_steer_gain(self, vx):
        """Seed 000 eq 38: K_vw(vx) = delta_r / delta_f [-] that makes the steady-state sideslip
        of the two-degree-of-freedom model with rear steer (eqs 33-37) zero.

        With beta = 0 the force and moment balances m vx r = Fyf + Fyr, (lf - t_f) Fyf =
        (lr + t_r) Fyr give the axle forces; the slip angles delta_f - lf r / vx and
        delta_r + lr r / vx then give

            K_vw = (m vx^2 a / (L' C_r) - lr) / (lf + m vx^2 b / (L' C_f)),

        a = lf - t_f, b = lr + t_r, L' = a + b (Abe, Vehicle Handling Dynamics, 2nd ed., 8.2):
        -lr / lf (opposite phase) at standstill, 0 at :attr:`rear_steer_sign_change_speed`,
        positive (same phase) above it. ``vx`` [m/s], a scalar or an array."""
        a, b = self.lf - self.trail_front, self.lr + self.trail_rear
        v2 = np.asarray(vx, float) ** 2
        arm = a + b
        return (self.mass * v2 * a / (arm * self.c_rear) - self.lr) / (self.lf + self.mass * v2 * b / (arm * self.c_front))

    @property
    def rear_steer_sign_change_speed(self) -> float:
        """The speed [m/s] where K_vw changes sign: sqrt(lr L' C_r / (m a))."""
        a, b = self.lf - self.trail_front, self.lr + self.trail_rear
        return math.sqrt(self.lr * (a + b) * self.c_rear / (self.mass * a))

    def state_matrices(self, vx: float) -> tuple[np.ndarray, np.ndarray]:
        """A (2x2), B (2,) of d[vy, r]/dt = A [vy, r] + B delta."""
        m, iz, a, b, cf, cr = self.mass, self.yaw_inertia, self.lf, self.lr, self.c_front, self.c_rear
        # Moment arms of the axle forces about the CG, shortened/lengthened by the trails.
        af, br = a - self.trail_front, b + self.trail_rear
        A = np.array([[-(cf + cr) / (m * vx), -vx - (a * cf - b * cr) / (m * vx)],
                      [-(af * cf - br * cr) / (iz * vx), -(af * a * cf + br * b * cr) / (iz * vx)]])
        return A, np.array([cf / m, af * cf / iz])

    def natural_frequency_damping(self, vx: float) -> tuple[float, float]:
        """Undamped natural frequency [rad/s] and damping ratio of the yaw mode at vx."""
        A, _ = self.state_matrices(vx)
        wn2 = np.linalg.det(A)
        return math.sqrt(wn2), -np.trace(A) / (2.0 * math.sqrt(wn2))



def derivatives(x: np.ndarray, delta: float, vx: float, p: BicycleModel) -> np.ndarray:
    """f(x, u, p): d[vy, r]/dt [m/s^2, rad/s^2] at state ``x`` = [vy, r], front road-wheel
    angle ``delta`` [rad] and speed ``vx`` [m/s] (the linear model above)."""
    a, b = p.state_matrices(vx)
    return a @ np.asarray(x, dtype=float) + b * delta
