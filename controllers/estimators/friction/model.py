"""The friction estimators' measurement models (seed 000 eqs 12, 13) on the ECU's planar model.

The state is the four wheel-road friction coefficients mu = [mu_fl, mu_fr, mu_rl, mu_rr]
(eq 10), a random walk (eq 11). The slip comes from the chain, and it matters: the tyre turns
a slip error into force through its slip stiffness, whatever mu; a 0.3 % error of the speed
estimate (0.05 m/s at 60 km/h) is a slip error of 0.003, about 250 N on this car's front
tyres, more than a friction change moves the force until the tyre nears its limit. The
slip's uncertainty is therefore carried in the channels' noise (:func:`noise_sigma`).
(Offsets of the slip estimate as extra states, one per wheel and one common, were tried and
not kept: in the tyre's mid range they trade against the friction, a moderately used tyre
being explained as well by a lower friction and a larger slip; over three development runs
the summed RMS error was 0.86 (UKF) and 0.77 (IMM) with them, 0.64 and 0.68 without.)
Given an :class:`OperatingPoint` (what the sensors and the estimator chain say about this
instant), the predicted measurements of ``n`` friction vectors (n, 4) are pure functions of
(mu, operating point, model)::

    tyre forces   Fx_i, Fy_i = MF(Fz_i, kappa_i, alpha_i; mu_i)              eqs 6-8, ECU .tir
    loads         Fz_i from ax, ay                                          eq 5
    z_x  = [ax, omega_dot_fl, ..., omega_dot_rr]                            eq 12
           ax          = (sum Fx_body - drag) / m                           eq 1
           omega_dot_i = (T_d,i - T_b,i - T_rr,i - R_i Fx_i) / I_w          eq 4
    z_xy = [ax, ay, r, mu_fl - mu_fr, mu_rl - mu_rr]                        eq 13
           ay          = sum Fy_body / m                                    eq 2
           r           = r_prev + T Mz / I_z                                eq 3 over one period
           mu_l - mu_r = the virtual measurements, "measured" as 0

The yaw rate is predicted one ECU period ahead of the previous measured yaw rate by the yaw
moment of eq 3: the state holds no yaw rate, so eq 13's r is in effect a measurement of the
yaw acceleration. The seed does not say what the virtual measurements are measured against;
here they are 0 with a wide noise (``side_difference_sigma``): a prior that the left and right
roads are alike, which the wheels' own measurements overrule on split friction (a
reconstruction, stated in the plug-in docs). T_b is the brake gain times the pressure, T_rr
the tyre's rolling-resistance torque (QSY1), both against the spin.

Every channel is expressed in units of its nominal noise (``sigma``): a filter's innovations
are then dimensionless and the likelihoods of the two measurement sets (eq 25) comparable,
whatever the channels' units (a Kalman filter's estimate does not change under such a scaling).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from controllers.common.magic_formula import LoadPoint, MagicFormula, wheel_sides
from controllers.common.planar import (PlanarParams, body_forces, longitudinal_acceleration, resisting_torque,
                                       wheel_loads, wheel_longitudinal_force, wheel_spin_acceleration)
from controllers.common.wheel import wheel_ground_speed, wheel_lateral_speed
from vehsim.ecu_api import GRAVITY, Calibration, SensorFrame

MEASUREMENT_SETS = ("longitudinal", "combined", "both")
N_STATE = 4          # mu_fl, mu_fr, mu_rl, mu_rr
STIFFNESS_STEP = (1e-3, 1e-3)   # central-difference steps of kappa [-] and alpha [rad]


@dataclass(frozen=True, eq=False)
class FrictionModel:
    """The ECU's model for friction estimation: planar parameters (eqs 1-5), its Magic
    Formula tyre (friction scaled by mu), brake gains [N m/bar] (4,), aerodynamic drag area
    times air density / 2 [kg/m] and which wheels sit on the other side of the tyre file
    (``side``: +1 / -1 per wheel)."""

    planar: PlanarParams
    tyre: MagicFormula
    brake_gain: np.ndarray
    drag: float
    side: np.ndarray

    @classmethod
    def from_calibration(cls, cal: Calibration) -> FrictionModel:
        v = cal.vehicle
        return cls(PlanarParams.from_calibration(cal), MagicFormula.from_params(cal.tyre.params, v.wheel.mu_test),
                   np.asarray(v.brake.gains, float), 0.5 * v.aero.air_density * v.aero.drag_area,
                   wheel_sides(cal.tyre.side))


@dataclass(frozen=True, eq=False)
class OperatingPoint:
    """One instant as the ECU knows it. Body frame, SI, per wheel (4,) fl fr rl rr.

    vx, vy [m/s] CG velocity (estimates); yaw_rate, yaw_rate_prev [rad/s] measured now and at
    the previous update; period [s]; ax, ay [m/s^2] body accelerations (ax pitch-compensated);
    steer [rad]; fz [N] loads (eq 5); kappa [-] slip (estimate); alpha [rad] slip angles;
    drive_torque, brake_torque [N m] (the brake torque and the rolling resistance, signed
    against the spin); wheel_accel [rad/s^2] measured; tyre: the tyres' load-dependent Magic
    Formula coefficients at ``fz``.
    """

    vx: float
    vy: float
    yaw_rate: float
    yaw_rate_prev: float
    period: float
    ax: float
    ay: float
    steer: np.ndarray
    fz: np.ndarray
    kappa: np.ndarray
    alpha: np.ndarray
    drive_torque: np.ndarray
    brake_torque: np.ndarray
    wheel_accel: np.ndarray
    tyre: LoadPoint


def slip_angles(vx: float, vy: float, yaw_rate: float, steer: np.ndarray, wheel_xy: np.ndarray) -> np.ndarray:
    """Slip angle of each wheel [rad] (4,), as the plant's tyre sees it: alpha = atan(v_y / |v_x|)
    of the wheel centre's velocity in wheel axes (ISO-W: a positive alpha gives a negative Fy)."""
    along = wheel_ground_speed(vx, vy, yaw_rate, steer, wheel_xy)
    return np.arctan(wheel_lateral_speed(vx, vy, yaw_rate, steer, wheel_xy) / np.maximum(np.abs(along), 1.0))


def operating_point(frame: SensorFrame, model: FrictionModel, vx: float, vy: float, kappa: np.ndarray,
                    yaw_rate_prev: float, period: float) -> OperatingPoint:
    """The operating point from the sensor frame and the chain's speed, lateral-velocity and
    slip estimates (eq 5 for the loads at the measured accelerations)."""
    p = model.planar
    ax = longitudinal_acceleration(frame.ax, p.pitch_gradient)
    fz = np.maximum(wheel_loads(ax, frame.ay, p), 0.0)
    against_spin = resisting_torque(model.brake_gain, frame.brake_pressure, model.tyre.rolling_resistance_torque(fz),
                                    frame.wheel_speed)
    return OperatingPoint(vx, vy, frame.yaw_rate, yaw_rate_prev, period, ax, frame.ay, frame.steer, fz,
                          np.asarray(kappa, float), slip_angles(vx, vy, frame.yaw_rate, frame.steer, p.wheel_xy),
                          frame.motor_torque, against_spin, frame.wheel_accel, model.tyre.at_load(fz))


def predict(mu: np.ndarray, op: OperatingPoint, model: FrictionModel,
            measurements: str) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """Predicted measurements (n, k) of ``measurements`` (one of :data:`MEASUREMENT_SETS`;
    "both" is z_x followed by z_xy's last four) for friction vectors ``mu`` (n, 4), not yet
    scaled, and the tyres' local stiffnesses (dFx/dkappa [N], dFy/dalpha [N/rad]) (4,) each at
    ``mu[0]`` (a filter's mean), by central differences evaluated in the same call."""
    p = model.planar
    n = len(mu)
    dk, da = STIFFNESS_STEP
    dkappa, dalpha = _steps(n)
    fx, fy = op.tyre.forces(op.kappa + dkappa, op.alpha + dalpha, np.vstack([mu, mu[:1], mu[:1], mu[:1], mu[:1]]),
                            model.side)
    stiffness = ((fx[n] - fx[n + 1]) / (2 * dk), (fy[n + 2] - fy[n + 3]) / (2 * da))
    fx, fy = fx[:n], fy[:n]
    sum_fx, sum_fy, mz = body_forces(fx, fy, op.steer, p).T               # eqs 1-3
    ax = (sum_fx - model.drag * op.vx * abs(op.vx)) / p.m                # eq 1
    cols = [ax]
    if measurements in ("longitudinal", "both"):
        spin = wheel_spin_acceleration(op.drive_torque, op.brake_torque, fx, p)   # eq 4
        cols.extend(spin.T)
    if measurements in ("combined", "both"):
        cols += [sum_fy / p.m, op.yaw_rate_prev + op.period * mz / p.iz,
                 mu[:, 0] - mu[:, 1], mu[:, 2] - mu[:, 3]]
    return np.column_stack(cols), stiffness


@functools.cache
def _steps(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The kappa and alpha increments (n + 4, 1) of :func:`predict`'s rows: none for the n
    states, then +-dk and +-da at the first."""
    dk, da = STIFFNESS_STEP
    kappa, alpha = np.zeros((n + 4, 1)), np.zeros((n + 4, 1))
    kappa[n:n + 2, 0], alpha[n + 2:, 0] = (dk, -dk), (da, -da)
    kappa.flags.writeable = alpha.flags.writeable = False
    return kappa, alpha


def measured(op: OperatingPoint, measurements: str) -> np.ndarray:
    """The measurement vector of ``measurements`` at this operating point, not yet scaled."""
    z = [op.ax]
    if measurements in ("longitudinal", "both"):
        z.extend(op.wheel_accel)
    if measurements in ("combined", "both"):
        z += [op.ay, op.yaw_rate, 0.0, 0.0]
    return np.array(z)


@dataclass(frozen=True)
class NoiseModel:
    """Nominal noise std of the measured channels and of the chain's estimates the model takes
    as inputs: ``accel`` [m/s^2] (ax, ay: sensor, drag, grade, roll), ``wheel_accel``
    [rad/s^2], ``yaw_rate`` [rad/s], ``side_difference`` [-] (the virtual measurements),
    ``slip`` [-] (of each wheel's slip estimate, beyond what the speed error makes of it),
    ``speed`` [m/s] (of the speed estimate: a slip error of speed / vx) and ``slip_angle``
    [rad] (of each slip angle, from the lateral velocity)."""

    accel: float
    wheel_accel: float
    yaw_rate: float
    side_difference: float
    slip: float
    speed: float
    slip_angle: float


def noise_sigma(measurements: str, noise: NoiseModel, op: OperatingPoint, model: FrictionModel,
                stiffness: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Noise std of each channel of ``measurements`` at this operating point (the scale of
    :func:`predict`): the sensor's and what the uncertain inputs make of it, through the
    tyre's local slip stiffness dFx/dkappa and cornering stiffness dFy/dalpha (``stiffness``,
    (4,) each, from :func:`predict`). Large in the tyre's linear range, where a slip
    error moves the force and mu does not; small near the limit, where mu sets the force."""
    p = model.planar
    slip = math.hypot(noise.slip, noise.speed / max(abs(op.vx), 1.0))
    dfx = np.abs(stiffness[0]) * slip                 # force error of each wheel [N]
    dfy = np.abs(stiffness[1]) * noise.slip_angle
    sig = [math.hypot(noise.accel, math.sqrt(float(dfx @ dfx)) / p.m)]
    if measurements in ("longitudinal", "both"):
        sig.extend(np.hypot(noise.wheel_accel, p.radius * dfx / p.wheel_inertia))
    if measurements in ("combined", "both"):
        moment = np.abs(p.wheel_xy[:, 0]) * dfy
        sig += [math.hypot(noise.accel, math.sqrt(float(dfy @ dfy)) / p.m),
                math.hypot(noise.yaw_rate, op.period * math.sqrt(float(moment @ moment)) / p.iz),
                noise.side_difference, noise.side_difference]
    return np.array(sig)


def used_friction(frame_force_x: np.ndarray, op: OperatingPoint, model: FrictionModel) -> np.ndarray:
    """The friction each wheel is seen to use (4,) [-]: its longitudinal force as its wheel
    dynamics measure it (``frame_force_x`` [N]) and its share of the lateral force m a_y in
    proportion to its load, over Fz. Model-free: a road has at least this friction, and one
    slipperier than the estimate shows as a use of mu_true / mu_estimate of it or more."""
    fz = np.maximum(op.fz, 0.05 * model.planar.m * GRAVITY / 4)
    lateral = model.planar.m * op.ay * fz / fz.sum()
    return np.hypot(frame_force_x, lateral) / fz


def measured_longitudinal_force(op: OperatingPoint, model: FrictionModel) -> np.ndarray:
    """Each wheel's Fx [N] (4,) from its dynamics, eq 4 solved for it: (T_d - T_b - I_w omega_dot) / R."""
    p = model.planar
    return wheel_longitudinal_force(op.drive_torque, op.brake_torque, op.wheel_accel, p.wheel_inertia, p.radius)
