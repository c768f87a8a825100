"""Sideslip from GNSS velocity and the IMU, without a tyre model (Bevly, Gerdes and Ryu, "Integrating
INS sensors with GPS velocity measurements for continuous estimation of vehicle sideslip", 2002).

A tyre-model observer (the tyre-force EKF) reads its sideslip from the forces the tyres make;
when a motor fails and a controller drives the front tyres past their peak at mu 0.3, its model
no longer matches the car and its sideslip runs away (-0.6 rad with the truth at -0.006 in
seed 003's M4 case). A kinematic estimator needs only what the car does: the body lateral
velocity integrates the measured lateral acceleration, and a GNSS fix with a heading (dual
antenna) measures it directly. State x = [vy, b] (body lateral velocity [m/s], lateral
accelerometer bias [m/s^2]), input the measured ay (the roll's gravity component removed
with the calibration's roll gradient), yaw rate r and the speed estimate vx:

    vy_k+1 = vy_k + T (ay_m - b - r vx)                  (the kinematics dvy/dt = ay - r vx)
    b_k+1  = b_k + w_b                                    (bias and the roll's g sin(phi): a walk)
    z      = -sin(psi_g) vX_g + cos(psi_g) vY_g = vy      (the fix's velocity in the body frame)

and beta = atan2(vy, vx). A fix measures the car at its stamp (``sample_time``, the receiver's
latency earlier): the update is made on the state the filter had then and the inputs since are
replayed (a short history, one entry per update), so the latency costs no accuracy.
Assumptions: the GNSS antenna at the CG (no lever arm), the IMU's ay at the CG (its offset
gives T r_dot x_imu, small), a flat road. Without GNSS it is an open-loop integrator: the
sigma says so.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from controllers.common.planar import lateral_acceleration, roll_gradient
from vehsim.ecu_api import Input, PluginContext, RateOptions, Signal, param

VY, BIAS = 0, 1


@dataclass(frozen=True, kw_only=True)
class KinematicSideslipOptions(RateOptions):
    accel_noise: float = param(0.3, unit="m/s^2", lo=1e-4, hi=10.0,
                               doc="std of the lateral acceleration the kinematics integrate (sensor noise, "
                                   "the IMU's lever arm, road bank)")
    bias_walk: float = param(0.2, unit="m/s^2/sqrt(s)", lo=0.0, hi=10.0,
                             doc="random walk of the bias (the roll's g sin(phi) changes with ay)")
    gnss_velocity_noise: float = param(0.05, unit="m/s", lo=1e-4, hi=10.0, doc="std of a GNSS velocity axis")
    gnss_heading_noise: float = param(0.005, unit="rad", lo=1e-5, hi=1.0, doc="std of the GNSS heading")
    gate: float = param(5.0, unit="-", lo=0.5, hi=1000.0, doc="normalised innovation that rejects a fix")
    history: float = param(0.3, unit="s", lo=0.0, hi=5.0,
                           doc="how far back a fix may measure (its latency) and still be replayed")
    min_speed: float = param(1.0, unit="m/s", lo=0.1, hi=30.0, doc="below this beta is 0")
    roll_compensation: bool = param(True, doc="remove the body roll's g sin(phi) from the measured ay "
                                              "(the calibration's roll gradient)")


class KinematicSideslip:
    """GNSS-aided kinematic sideslip (module docstring): outputs beta [rad] and vy [m/s]."""

    Options = KinematicSideslipOptions
    INPUTS = (Input("vx", "m/s", "speed estimate"),)
    OUTPUTS = (Signal("beta", "rad", "sideslip at the CG"), Signal("vy", "m/s", "body lateral velocity"))
    SIGNALS = (Signal("beta_sigma", "rad", "std of beta"), Signal("bias", "m/s^2", "lateral accelerometer bias"),
               Signal("innovation", "-", "normalised innovation of the last fix (NaN: none this update)"),
               Signal("fixes_rejected", "-", "fixes the gate rejected so far"))

    def __init__(self, options: KinematicSideslipOptions = KinematicSideslipOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        o, T = self.options, ctx.period
        kf = KalmanFilter(dim_x=2, dim_z=1, dim_u=1)
        kf.F = np.array([[1.0, -T], [0.0, 1.0]])
        kf.B = np.array([[T], [0.0]])
        kf.H = np.array([[1.0, 0.0]])
        kf.Q = np.diag([(o.accel_noise * T) ** 2, o.bias_walk ** 2 * T])
        kf.P = np.diag([0.5 ** 2, 0.5 ** 2])
        self._kf, self._period = kf, T
        self._roll_grad = roll_gradient(ctx.calibration) if o.roll_compensation else 0.0
        # per update: (time, x, P before the prediction, input): what a late fix replays
        self._past: deque = deque(maxlen=max(int(math.ceil(o.history / T)), 1) + 1)
        self._last_fix = -math.inf
        self._rejected = 0

    def _fix(self, sensors, v: float) -> float:
        """The update on a fresh fix at its stamp, the inputs since replayed; its normalised
        innovation (NaN: no fix or too old to replay)."""
        g, stamp = sensors.gnss, sensors.sample_time("gnss")
        if g is None or not sensors.is_fresh("gnss") or not stamp > self._last_fix:
            return math.nan
        self._last_fix = stamp
        past = [p for p in self._past if p[0] >= stamp - 0.5 * self._period]
        if not past or past[0][0] > stamp + 0.5 * self._period:   # older than the history
            return math.nan
        o, kf = self.options, self._kf
        kf.x, kf.P = past[0][1].copy(), past[0][2].copy()
        kf.predict(u=past[0][3])                        # to the update the fix measured at
        z = -math.sin(g.heading) * g.vx + math.cos(g.heading) * g.vy
        r_var = o.gnss_velocity_noise ** 2 + (v * o.gnss_heading_noise) ** 2
        innovation = (z - kf.x[VY, 0]) / math.sqrt(kf.P[VY, VY] + r_var)
        if abs(innovation) <= o.gate or self._rejected >= 5:
            kf.update(np.array([[z]]), R=np.array([[r_var]]))
            self._rejected = 0
        else:
            self._rejected += 1
        for _, _, _, u in past[1:]:
            kf.predict(u=u)
        return innovation

    def update(self, t, sensors, inputs, last_command):
        kf = self._kf
        vx = float(inputs["vx"])
        ay = lateral_acceleration(sensors.ay, self._roll_grad)
        u = np.array([[ay - sensors.yaw_rate * vx]])           # dvy/dt = ay - r vx
        stamp = sensors.sample_time("gyro")          # the time the IMU sample measured
        self._past.append((stamp if stamp == stamp else float(t), kf.x.copy(), kf.P.copy(), u))
        kf.predict(u=u)
        innovation = self._fix(sensors, max(vx, 0.0))
        vy = float(kf.x[VY, 0])
        v = max(vx, self.options.min_speed)
        beta = math.atan2(vy, v) if vx >= self.options.min_speed else 0.0
        return {"beta": beta, "vy": vy, "beta_sigma": math.sqrt(kf.P[VY, VY]) / v,
                "bias": float(kf.x[BIAS, 0]), "innovation": innovation, "fixes_rejected": float(self._rejected)}
