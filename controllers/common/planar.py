"""The seed 000 planar vehicle model (eqs 1-5) as pure functions of (state, input, parameters).

Body frame x forward, y left; wheel order fl fr rl rr; SI units. The ECU builds
:class:`PlanarParams` from its calibration; nothing here reads the plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vehsim.ecu_api import GRAVITY, Calibration


@dataclass(frozen=True)
class PlanarParams:
    """m [kg], iz [kg m^2], lf, lr, h [m], track_front, track_rear [m], radius (4,) [m]
    (effective rolling radii), wheel_inertia [kg m^2], pitch_gradient [rad/(m/s^2)] (body
    pitch per longitudinal acceleration, + nose down for braking: see :func:`pitch_gradient`),
    roll_gradient [rad/(m/s^2)] (body roll per lateral acceleration, :func:`roll_gradient`)."""

    m: float
    iz: float
    lf: float
    lr: float
    h: float
    track_front: float
    track_rear: float
    radius: np.ndarray
    wheel_inertia: float
    pitch_gradient: float
    roll_gradient: float

    @classmethod
    def from_calibration(cls, cal: Calibration) -> PlanarParams:
        """The ECU's planar model parameters: its vehicle file and its tyre's radii."""
        v = cal.vehicle
        return cls(v.mass.total, v.mass.yaw_inertia, v.mass.cg_to_front_axle, v.mass.cg_to_rear_axle,
                   v.mass.cg_height, v.track.front, v.track.rear, np.asarray(cal.tyre.rolling_radius, float),
                   v.wheel.spin_inertia, pitch_gradient(cal), roll_gradient(cal))

    @property
    def wheelbase(self) -> float:
        return self.lf + self.lr

    @property
    def wheel_xy(self) -> np.ndarray:
        """(4, 2) wheel centres from the CG [m]."""
        bf, br = self.track_front / 2, self.track_rear / 2
        return np.array([[self.lf, bf], [self.lf, -bf], [-self.lr, br], [-self.lr, -br]])


def pitch_gradient(cal: Calibration) -> float:
    """Quasi-static body pitch per longitudinal acceleration, d theta / d a_x [rad/(m/s^2)]
    (negative: accelerating pitches the nose up, theta + nose down).

    The load transfer m a_x h / l (eq 5) compresses one axle and extends the other through the
    wheel rate in series with the tyre's vertical stiffness (no anti-dive / anti-squat
    geometry): theta = -(m a_x h / (2 l^2)) (1 / k_f + 1 / k_r), k the series rates per wheel.
    """
    v = cal.vehicle
    kt = float(cal.tyre.params["VERTICAL_STIFFNESS"])
    series = [1.0 / (1.0 / axle.wheel_rate + 1.0 / kt) for axle in (v.suspension.front, v.suspension.rear)]
    l = v.wheelbase
    return -v.mass.total * v.mass.cg_height / (2.0 * l * l) * (1.0 / series[0] + 1.0 / series[1])


def longitudinal_acceleration(specific_force_x: float, pitch_grad: float) -> float:
    """a_x [m/s^2] from the accelerometer's specific force f_x [m/s^2] of a pitching body:
    f_x = a_x - g sin(theta) (theta + nose down), theta = pitch_grad a_x (small angles), so
    a_x = f_x / (1 - g pitch_grad). Without it 0.8 g of braking reads about 4 % too high,
    an error that integrates to metres per second."""
    return specific_force_x / (1.0 - GRAVITY * pitch_grad)


def roll_gradient(cal: Calibration) -> float:
    """Quasi-static body roll per lateral acceleration, d phi / d a_y [rad/(m/s^2)] (positive:
    cornering to the left rolls the right side down, phi + right side down).

    Springs and anti-roll bars, (k_wheel / 2 + k_bar) B^2 per axle, in series with the tyres'
    vertical stiffness (k_t / 2) B^2, roll axis at the ground (the wheels travel on vertical
    slides), all the mass at the CG height h: phi = m h a_y / (K_front + K_rear - m g h).
    """
    v = cal.vehicle
    kt = float(cal.tyre.params["VERTICAL_STIFFNESS"])
    k_roll = 0.0
    for axle, b in ((v.suspension.front, v.track.front), (v.suspension.rear, v.track.rear)):
        k_susp = (0.5 * axle.wheel_rate + axle.anti_roll) * b * b
        k_roll += 1.0 / (1.0 / k_susp + 1.0 / (0.5 * kt * b * b))
    mh = v.mass.total * v.mass.cg_height
    return mh / (k_roll - mh * GRAVITY)


def lateral_acceleration(specific_force_y: float, roll_grad: float) -> float:
    """a_y [m/s^2] from the accelerometer's specific force f_y [m/s^2] of a rolling body:
    f_y = a_y + g sin(phi) (phi + right side down), phi = roll_grad a_y (small angles), so
    a_y = f_y / (1 + g roll_grad). evoque_ev rolls 6.2 deg/g: its accelerometer reads 11 % high."""
    return specific_force_y / (1.0 + GRAVITY * roll_grad)


def wheel_loads(ax: float, ay: float, p: PlanarParams) -> np.ndarray:
    """Eq 5: quasi-static tyre loads [N] (4,) at accelerations ax, ay [m/s^2] (mean track B)."""
    m, l, h = p.m, p.wheelbase, p.h
    b = 0.5 * (p.track_front + p.track_rear)
    front, rear = m * GRAVITY * p.lr / (2 * l), m * GRAVITY * p.lf / (2 * l)
    dlong = m * ax * h / (2 * l)
    return np.array([front - dlong - m * ay * h * p.lr / (b * l), front - dlong + m * ay * h * p.lr / (b * l),
                     rear + dlong - m * ay * h * p.lf / (b * l), rear + dlong + m * ay * h * p.lf / (b * l)])


def body_forces(fx: np.ndarray, fy: np.ndarray, steer: np.ndarray, p: PlanarParams) -> np.ndarray:
    """Eqs 1-3 with a steer angle per wheel (4WS): [sum Fx, sum Fy] [N] in the body frame and
    the yaw moment Mz [N m] about the CG of tyre forces ``fx``, ``fy`` (..., 4) in wheel axes;
    returns (..., 3) (one row per set of forces, e.g. a filter's sigma points)."""
    c, s = np.cos(steer), np.sin(steer)
    fxb, fyb = c * fx - s * fy, s * fx + c * fy
    xy = p.wheel_xy
    return np.stack([fxb.sum(axis=-1), fyb.sum(axis=-1), (xy[:, 0] * fyb - xy[:, 1] * fxb).sum(axis=-1)], axis=-1)


def wheel_spin_acceleration(drive_torque: np.ndarray, brake_torque: np.ndarray, fx: np.ndarray,
                            p: PlanarParams) -> np.ndarray:
    """Eq 4: omega_dot [rad/s^2] (4,) = (T_d - T_b - R F_x) / I_w."""
    return (np.asarray(drive_torque) - np.asarray(brake_torque) - p.radius * np.asarray(fx)) / p.wheel_inertia


def resisting_torque(brake_gain: np.ndarray, brake_pressure: np.ndarray, rolling_resistance: np.ndarray | float,
                     wheel_speed: np.ndarray) -> np.ndarray:
    """T_b of eq 4 [N m] (4,): the friction brake k_brk p (``brake_gain`` [N m/bar], pressure
    [bar], negative pressures as 0) plus the rolling-resistance torque [N m], against the spin
    (signed by ``wheel_speed``)."""
    return (brake_gain * np.maximum(brake_pressure, 0.0) + rolling_resistance) * np.sign(wheel_speed)


def wheel_longitudinal_force(drive_torque: np.ndarray, brake_torque: np.ndarray, wheel_accel: np.ndarray,
                             wheel_inertia: float, radius: np.ndarray | float) -> np.ndarray:
    """Eq 4 solved for the tyre force: F_x [N] (4,) = (T_d - T_b - I_w omega_dot) / R."""
    return (drive_torque - brake_torque - wheel_inertia * wheel_accel) / radius
