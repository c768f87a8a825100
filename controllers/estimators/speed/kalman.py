"""Vehicle speed by an extended Kalman filter on wheel speeds and ax, with the tyre radius as an
estimated parameter (seed 002 section 2.5.1: the Kalman filter of Gustafsson et al. 2001 is
+-0.25 m/s with a fixed radius, +-0.05 m/s with the radius estimated).

State x = [v, b, s]: the CG forward speed [m/s], the accelerometer offset [m/s^2] (sensor
bias plus the grade) and the radius scale [-] (true radii = s x the calibration's).
Process, over the period T with the measured, pitch-compensated acceleration a_m::

    v+ = v + T (a_m - b),   b+ = b,   s+ = s           Q = diag(q_a^2 T^2, q_b^2 T, q_s^2 T)

Measurement of wheel i (its speed omega_i [rad/s])::

    omega_i = v_g,i(v) (1 + kappa_i) / (s R_i)
    v_g,i   = (v - r y_i) cos(delta_i) + r x_i sin(delta_i)     (wheel ground speed, vy ~ 0)
    kappa_i = the slip its motor and brake torques imply in the tyre's linear range
              (``measurements.expected_slip``, option ``slip_model``; 0 without)
    var_i   = sigma_w^2 + ((sigma_k + e_k |kappa_i| + e_y |ay| / g) omega_i)^2

The slip model underestimates the slip as the tyre nears its friction limit (on dry asphalt
at 0.8 g: 0.034 against 0.042), hence its relative error e_k in the wheels' noise.

A wheel whose normalised innovation exceeds ``gate`` (it spins or locks beyond what its
torque explains) is left out of that update; the others update jointly (filterpy's
ExtendedKalmanFilter with the accepted rows). With every wheel out the filter integrates
the accelerometer. The radius learns only while every wheel rolls almost freely and the car
runs straight (small |ax|, torque-implied slip and yaw rate: in a corner the left/right
spread of the wheel speeds, which depends on the radius through r B / (s R), is distorted
by the load transfer's effect on the effective radii and would teach a wrong radius), and
only once that has held for ``radius_learning_settle``: a turn leaves a speed error (the
prediction integrates ax, which is not dv/dt while vy r != 0) that the wheels must correct
first, or the radius takes part of it at every turn and walks (a 1 h soak of lane changes
and half turns without GNSS: scale 0.76, vx 24 % low, before the settle time). Otherwise it
is a consider parameter (Schmidt-Kalman: not updated, its uncertainty and correlations kept). From wheels and ax alone it is observable only while the
speed changes; with GNSS (``use_gnss``, when the sensor suite has it) it is observable at
any speed: the GNSS ground speed is a direct measurement of v (latency bridged with ax).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from controllers.common.wheel import wheel_ground_speed
from controllers.estimators.speed.measurements import (WheelModel, body_acceleration, cg_speeds,
                                                       expected_slip)
from vehsim.ecu_api import GRAVITY, PluginContext, RateOptions, Signal, param

V, B, S = 0, 1, 2   # state slices: speed, accelerometer offset, radius scale


@dataclass(frozen=True, kw_only=True)
class KalmanSpeedOptions(RateOptions):
    accel_noise: float = param(0.1, unit="m/s^2", lo=1e-4, hi=10.0,
                               doc="q_a: std of the integrated acceleration (sensor noise and "
                                   "what the model leaves out: vy r, pitch, road)")
    offset_walk: float = param(0.002, unit="m/s^2/sqrt(s)", lo=0.0, hi=1.0, doc="q_b: offset random walk")
    radius_walk: float = param(2e-4, unit="1/sqrt(s)", lo=0.0, hi=0.1, doc="q_s: radius-scale random walk")
    radius_sigma: float = param(0.01, unit="-", lo=0.0, hi=0.5, doc="initial std of the radius scale")
    estimate_radius: bool = param(True, doc="false: the radius scale stays 1 (the calibration's radii)")
    wheel_noise: float = param(0.05, unit="rad/s", lo=1e-5, hi=10.0, doc="sigma_w: wheel-speed sensor noise")
    slip_sigma: float = param(0.003, unit="-", lo=0.0, hi=1.0, doc="sigma_k: slip uncertainty of a wheel")
    slip_model: bool = param(True, doc="expect the slip the wheel torques imply (linear tyre)")
    slip_model_error: float = param(1.0, unit="-", lo=0.0, hi=10.0,
                                    doc="e_k: relative error of the torque-implied slip")
    cornering_error: float = param(0.02, unit="1/g", lo=0.0, hi=1.0,
                                   doc="e_y: relative error of a wheel's kinematics per g of ay")
    gate: float = param(3.0, unit="-", lo=0.5, hi=100.0, doc="normalised innovation that rejects a wheel")
    pitch_compensation: bool = param(True, doc="remove the body pitch's gravity component from ax")
    radius_learning_accel: float = param(2.0, unit="m/s^2", lo=0.0, hi=50.0,
                                         doc="the radius learns only below this |ax| ...")
    radius_learning_slip: float = param(0.01, unit="-", lo=0.0, hi=1.0,
                                        doc="... and this torque-implied |slip| on every wheel ...")
    radius_learning_yaw_rate: float = param(0.03, unit="rad/s", lo=0.0, hi=10.0,
                                            doc="... and this |yaw rate| (straight driving) ...")
    radius_learning_settle: float = param(1.0, unit="s", lo=0.0, hi=60.0,
                                          doc="... held for this long (after a turn the wheels first "
                                              "correct the speed, then the radius may learn)")
    reacquire_time: float = param(0.5, unit="s", lo=0.0, hi=60.0,
                                  doc="every wheel gated out this long while they agree with each "
                                      "other: the estimate has drifted, restart it from the wheels")
    use_gnss: bool = param(True, doc="use GNSS speed fixes when the sensor suite has GNSS")
    gnss_speed_noise: float = param(0.07, unit="m/s", lo=1e-4, hi=10.0, doc="std of the GNSS speed")
    gnss_gate: float = param(6.0, unit="-", lo=0.5, hi=1000.0,
                             doc="normalised innovation that rejects a GNSS speed (multipath)")
    gnss_reacquire_fixes: int = param(5, lo=1, hi=1000,
                                      doc="this many GNSS fixes rejected in a row: trust the next one")


class KalmanSpeed:
    """EKF fusing wheel speeds and ax; estimates the accelerometer offset and the tyre radius."""

    Options = KalmanSpeedOptions
    INPUTS = ()
    OUTPUTS = (Signal("vx", "m/s", "CG forward speed"),
               Signal("radius_scale", "-", "estimated tyre radius / calibration radius s"))
    SIGNALS = (Signal("vx_sigma", "m/s", "standard deviation of the speed estimate"),
               Signal("offset", "m/s^2", "estimated accelerometer offset b"),
               Signal("wheels_used", "-", "wheels accepted by the innovation gate"),
               Signal("innovation", "-", "normalised innovation of each wheel", per_wheel=True),
               Signal("expected_slip", "-", "slip each wheel's torques imply", per_wheel=True))

    def __init__(self, options: KalmanSpeedOptions = KalmanSpeedOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        o, T = self.options, ctx.period
        self._model = WheelModel.from_calibration(ctx.calibration)
        self._period = T
        kf = ExtendedKalmanFilter(dim_x=3, dim_z=4)
        kf.F = np.eye(3)
        kf.F[V, B] = -T
        kf.B = np.array([[T], [0.0], [0.0]])
        q_s = o.radius_walk if o.estimate_radius else 0.0
        kf.Q = np.diag([(o.accel_noise * T) ** 2, o.offset_walk ** 2 * T, q_s ** 2 * T])
        kf.P = np.diag([1.0, 0.05 ** 2, (o.radius_sigma if o.estimate_radius else 0.0) ** 2])
        self._kf = kf
        self._started = False
        self._gated_for = 0.0    # s since a wheel last passed the gate
        self._calm_for = 0.0     # s the radius-learning conditions have held
        self._gnss_rejected = 0  # GNSS fixes rejected in a row

    # measurement model h(x) and its Jacobian for the accepted wheels ``rows``: the wheel
    # ground speed is linear in v (c_i v + d_i: ``ground_per_v``, ``offset``)
    @staticmethod
    def _hx(x, ground_per_v, offset, gain, rows):
        v, s = x[V, 0], x[S, 0]
        return ((ground_per_v[rows] * v + offset[rows]) * gain[rows] / s).reshape(-1, 1)

    @staticmethod
    def _jacobian(x, ground_per_v, offset, gain, rows):
        v, s = x[V, 0], x[S, 0]
        jac = np.zeros((len(rows), 3))
        jac[:, V] = ground_per_v[rows] * gain[rows] / s
        jac[:, S] = -(ground_per_v[rows] * v + offset[rows]) * gain[rows] / (s * s)
        return jac

    def update(self, t, sensors, inputs, last_command):
        o, kf, m = self.options, self._kf, self._model
        a_m = body_acceleration(sensors, m, o.pitch_compensation)
        if not self._started:     # start at the wheels' median speed
            kf.x = np.array([[float(np.median(cg_speeds(sensors, m)))], [0.0], [1.0]])
            self._started = True
        else:
            kf.predict(u=np.array([[a_m]]))
        kappa = expected_slip(sensors, m, a_m) if o.slip_model else np.zeros(4)
        rows, nis = self._wheel_update(sensors, kappa, a_m)
        if o.use_gnss and sensors.gnss is not None and sensors.is_fresh("gnss"):
            self._gnss_update(t, sensors, a_m)
        kf.x[V, 0] = max(kf.x[V, 0], 0.0)      # no reverse gear: the car never rolls backwards driven
        x = kf.x[:, 0]
        return {"vx": float(x[V]), "vx_sigma": math.sqrt(max(kf.P[V, V], 0.0)), "offset": float(x[B]),
                "radius_scale": float(x[S]), "wheels_used": float(rows.size),
                "innovation": nis, "expected_slip": kappa}

    def _wheel_update(self, sensors, kappa, a_m):
        """Gate each wheel on its normalised innovation, update with the accepted ones; the
        radius learns only while every wheel rolls almost freely (else it is a consider
        parameter: its variance joins the wheels' noise, it is not updated)."""
        o, kf, m = self.options, self._kf, self._model
        steer = sensors.steer
        ground_per_v = np.cos(steer)     # the wheel ground speed is ground_per_v v + offset
        offset = wheel_ground_speed(0.0, 0.0, sensors.yaw_rate, steer, m.planar.wheel_xy)
        z = sensors.wheel_speed
        # the kinematics leave out the sideslip and the slip angles: uncertain in proportion to ay
        relative = o.slip_sigma + o.slip_model_error * np.abs(kappa) + o.cornering_error * abs(sensors.ay) / GRAVITY
        var = o.wheel_noise ** 2 + (relative * z) ** 2
        model = (ground_per_v, offset, (1.0 + kappa) / m.radius)
        # h and H at the prior, once: the gate and the (linearised) update both use them
        h = self._hx(kf.x, *model, ALL_WHEELS)[:, 0]
        jac = self._jacobian(kf.x, *model, ALL_WHEELS)
        nis = np.abs(z - h) / np.sqrt(np.einsum("ij,jk,ik->i", jac, kf.P, jac) + var)
        rows = np.flatnonzero(nis <= o.gate)
        self._gated_for = 0.0 if rows.size else self._gated_for + self._period
        if rows.size == 0:
            self._reacquire(sensors, a_m)
            return rows, nis
        calm = (rows.size == 4 and abs(a_m) <= o.radius_learning_accel
                and float(np.max(np.abs(kappa))) <= o.radius_learning_slip
                and abs(sensors.yaw_rate) <= o.radius_learning_yaw_rate)
        # Not at once: a turn leaves a speed error (ax is not dv/dt while vy r != 0) that the
        # wheels must correct first, or the radius absorbs part of it at every turn.
        self._calm_for = self._calm_for + self._period if calm else 0.0
        learn = calm and self._calm_for > o.radius_learning_settle
        z_rows, h_rows, jac_rows, r_rows = z[rows].reshape(-1, 1), h[rows].reshape(-1, 1), jac[rows], np.diag(var[rows])
        if learn and o.estimate_radius:
            kf.update(z_rows, lambda x: jac_rows, lambda x: h_rows, R=r_rows)
        else:
            schmidt_update(kf, S, z_rows, h_rows, jac_rows, r_rows)
        return rows, nis

    def _reacquire(self, sensors, a_m: float) -> None:
        """Every wheel gated out for ``reacquire_time`` while the car neither drives nor brakes
        (small |ax|, no brake pressure, small motor torque) and the wheels agree with each
        other: the estimate has drifted (locked or spinning wheels agree too, hence the
        conditions); restart the speed from the wheels."""
        o, kf, m = self.options, self._kf, self._model
        if (self._gated_for < o.reacquire_time or abs(a_m) > 0.5
                or float(np.max(sensors.brake_pressure)) > 1.0
                or float(np.max(np.abs(sensors.motor_torque))) > 50.0):
            return
        v_i = cg_speeds(sensors, m, kf.x[S, 0])
        spread = o.gate * o.wheel_noise * float(np.mean(m.radius))
        if np.ptp(v_i) < spread:
            kf.x[V, 0] = float(np.median(v_i))
            kf.P[V, :] = kf.P[:, V] = 0.0
            kf.P[V, V] = spread ** 2
            self._gated_for = 0.0

    def _gnss_update(self, t, sensors, a_m):
        """The GNSS ground speed, brought forward over its latency with the measured
        acceleration, as a measurement of v (sideslip neglected); gated like a wheel."""
        o, kf = self.options, self._kf
        fix = sensors.gnss
        z = math.hypot(fix.vx, fix.vy) + a_m * max(t - fix.time, 0.0)
        if abs(z - kf.x[V, 0]) > o.gnss_gate * math.sqrt(kf.P[V, V] + o.gnss_speed_noise ** 2):
            self._gnss_rejected += 1
            if self._gnss_rejected < o.gnss_reacquire_fixes:
                return
            # fix after fix disagrees: the estimate has drifted, not the receiver, and the
            # wheels it leaned on may roll on another radius than the calibration's: open
            # both up, the GNSS speed and free rolling will settle them
            kf.P[V, :] = kf.P[:, V] = 0.0
            kf.P[V, V] = (z - kf.x[V, 0]) ** 2
            if o.estimate_radius:
                kf.P[S, :] = kf.P[:, S] = 0.0
                kf.P[S, S] = max(o.radius_sigma, 0.1) ** 2
        self._gnss_rejected = 0
        kf.update(np.array([[z]]), _gnss_jacobian, _gnss_hx, R=np.array([[o.gnss_speed_noise ** 2]]))


ALL_WHEELS = np.arange(4)


def _gnss_hx(x):
    return x[V:V + 1]


def _gnss_jacobian(x):
    jac = np.zeros((1, 3))
    jac[0, V] = 1.0
    return jac


def schmidt_update(kf: ExtendedKalmanFilter, index: int, z: np.ndarray, h: np.ndarray,
                   jac: np.ndarray, R: np.ndarray) -> None:
    """The Schmidt-Kalman update of ``kf`` with state ``index`` a consider parameter: the
    optimal gain K = P H^T S^-1, S = H P H^T + R, with the consider row set to zero (the
    parameter is not updated, its uncertainty still widens S and enters the other states'
    gains through their correlation with it), and the covariance by the Joseph form
    P+ = (I - K H) P (I - K H)^T + K R K^T, which holds for any gain (Simon, Optimal State
    Estimation, 2006, sec. 7.4). filterpy's update has no consider states; this is its
    algebra with K[index] = 0."""
    P = kf.P
    S = jac @ P @ jac.T + R
    gain = P @ jac.T @ np.linalg.inv(S)
    gain[index, :] = 0.0
    kf.x = kf.x + gain @ (z - h)
    i_kh = np.eye(P.shape[0]) - gain @ jac
    kf.P = i_kh @ P @ i_kh.T + gain @ R @ gain.T
