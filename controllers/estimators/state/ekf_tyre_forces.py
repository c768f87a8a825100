"""Tyre-force virtual sensing (seed 004): a joint state and cornering-stiffness EKF whose
Jacobians are central finite differences of the estimation model itself.

* State (seed 004 eq 1, stiffnesses appended): [r, psi, beta, x, y, c_f, c_r]
  (:mod:`.estimation_model`); process noise the seed's (Q_r 1e-2 (rad/s)^2, Q_psi 1e-2 rad^2,
  Q_beta 1 deg^2, Q_x = Q_y 1e-2 m^2, per 10 ms update, scaled with the period) and a random
  walk of the stiffnesses (zero-order hold with random walk, seed 004 III).
* Input: the measured front road-wheel angle, the absolute speed v = vx / cos(beta) and the
  roll- and pitch-corrected accelerations. vx is the chain's speed estimate when an input is
  bound, else integrated from the IMU, dvx/dt = a_x + r vy with vy = vx beta (seed 004:
  "numerically integrated from IMU measured vehicle body accelerations"), pulled towards the
  wheels' speed with a time constant against the accelerometer bias. vy is not integrated a
  second time on its own: the filter's sideslip is that integration (dbeta/dt = a_y / v - r
  through the model) corrected by the measured a_y, where a lone integration drifts.
* Measurements: seed 004 eq 2's four wheel speeds (times the calibrated radii [m/s]) and the
  IMU's yaw rate and lateral acceleration (``lateral_acceleration``; the seed's IMU "also
  serve[s] as measurement data"). Eq 2's first two channels, steer and absolute speed, are the
  model's inputs and carry nothing about its state, so they are inputs here. Without a_y the
  sideslip is observable only through the front wheel speeds' (vy + lf r) sin(delta), a
  fraction of a m/s per radian that the wheels' unmodelled slip swamps: the sideslip and the
  stiffnesses then drift together along the direction the yaw rate cannot see.
* Jacobians: F = d transition / dx and H = d h / dx by central differences
  (:func:`controllers.common.jacobian.central_difference`) of whichever model the ``model``
  option names: the filter never sees the model's equations.
* Longitudinal forces in open loop per wheel from the wheel dynamics
  I_w omega_dot = T_motor - k_brk p - r_l Fx - M_rr (seed 004 III, Table I's brake constants
  from the ECU's vehicle file; M_rr the ECU tyre's rolling resistance, ``rolling_resistance``).
* Published: beta and its sigma, the lateral velocity vx tan(beta) (the ``vy`` input of the
  friction estimators), per-axle Fy (the model's; c alpha for the single track),
  per-wheel Fx, the two stiffnesses and their sigma.

Below ``min_speed`` the filter only predicts, so the stiffnesses hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from controllers.common.jacobian import central_difference
from controllers.common.magic_formula import MagicFormula
from controllers.common.planar import (PlanarParams, lateral_acceleration, longitudinal_acceleration,
                                       resisting_torque, wheel_loads, wheel_longitudinal_force)
from controllers.common.wheel import cg_speed_from_wheels
from controllers.estimators.state.estimation_model import (BETA, CF, CR, MODEL_NAMES, N_MEASUREMENT, N_STATE,
                                                           STATE_SCALE, EstimationModel, measurement,
                                                           transition)
from vehsim.ecu_api import ConfigError, Input, PluginContext, RateOptions, Signal, param

SEED_PERIOD = 0.01   # s: seed 004's 100 Hz, the period its process noise values are per


@dataclass(frozen=True, kw_only=True)
class EkfTyreForceOptions(RateOptions):
    model: str = param("single_track", choices=MODEL_NAMES, doc="estimation model (estimation_model.py)")
    aligning_moment: bool = param(False, doc="single track: the tyres' aligning moments in the yaw balance "
                                             "(pneumatic trails of the ECU tyre; the seed's model has none)")
    q_yaw_rate: float = param(1e-2, unit="(rad/s)^2", lo=0.0, hi=10.0, doc="seed 004's Q of the yaw rate")
    q_yaw: float = param(1e-2, unit="rad^2", lo=0.0, hi=10.0, doc="seed 004's Q of the yaw")
    q_sideslip_deg2: float = param(1.0, unit="deg^2", lo=0.0, hi=100.0, doc="seed 004's Q of the sideslip")
    q_position: float = param(1e-2, unit="m^2", lo=0.0, hi=100.0, doc="seed 004's Q of x and y")
    stiffness_walk: float = param(0.05, unit="1/sqrt(s)", lo=0.0, hi=10.0,
                                  doc="random walk of c_f, c_r, relative to the nominal stiffness")
    stiffness_sigma0: float = param(0.3, lo=0.0, hi=10.0, doc="initial std of c_f, c_r, relative")
    stiffness_range: tuple[float, float] = param((0.2, 3.0), lo=0.01, hi=100.0,
                                                 doc="c_f, c_r clipped to this range times the nominal")
    wheel_speed_sigma: float = param(2.0, unit="m/s", lo=1e-4, hi=10.0,
                                     doc="noise of a wheel speed x radius (with the unmodelled slip)")
    yaw_rate_sigma: float = param(0.005, unit="rad/s", lo=1e-5, hi=1.0, doc="noise of the measured yaw rate")
    ay_sigma: float = param(0.15, unit="m/s^2", lo=1e-4, hi=10.0, doc="noise of the lateral acceleration")
    speed_tau: float = param(2.0, unit="s", lo=0.01, hi=1000.0,
                             doc="IMU-integrated vx: time constant of its pull to the wheels' speed")
    lateral_acceleration: bool = param(True, doc="measure a_y (false: the wheel speeds and the yaw rate only)")
    min_speed: float = param(3.0, unit="m/s", lo=0.0, hi=50.0, doc="below: predict only")
    rolling_resistance: bool = param(True, doc="take the ECU tyre's rolling resistance out of Fx")

    def validate(self, source, prefix):
        def where(key):
            return f"{prefix}.{key}" if prefix else key
        lo, hi = self.stiffness_range
        if not lo < hi:
            raise ConfigError(source, where("stiffness_range"), self.stiffness_range,
                              "must be (low, high) with low < high")
        if self.aligning_moment and self.model != "single_track":
            raise ConfigError(source, where("aligning_moment"), True,
                              f"only the single_track model has it (model = {self.model!r})")


class StiffnessEKF(ExtendedKalmanFilter):
    """filterpy's EKF with the nonlinear transition: x+ = f(x, u), F its Jacobian (set by
    :meth:`predict_model` before filterpy's covariance step)."""

    def predict_model(self, u: np.ndarray, model: EstimationModel, dt: float) -> None:
        self.F, self._next = central_difference(transition, self.x[:, 0], u, model, dt, scale=STATE_SCALE,
                                                batched=True, with_value=True)
        self.predict()

    def predict_x(self, u=0):
        self.x = self._next.reshape(-1, 1)


class EkfTyreForces:
    """Joint state / cornering-stiffness EKF (seed 004), Jacobians from the model."""

    Options = EkfTyreForceOptions
    INPUTS = (Input("vx", "m/s", "CG forward speed estimate (default: integrated from the IMU)", optional=True),
              Input("mu", "-", "road friction under each wheel, for the planar model's tyres (default: the "
                               "calibration's, Calibration.friction)", per_wheel=True, optional=True))
    OUTPUTS = (Signal("beta", "rad", "sideslip at the CG"),
               Signal("vy", "m/s", "CG lateral velocity vx tan(beta), for consumers such as the friction estimators"),
               Signal("fy_front", "N", "front axle lateral force (tyre axes)"),
               Signal("fy_rear", "N", "rear axle lateral force (tyre axes)"),
               Signal("fx", "N", "longitudinal tyre force (open loop, wheel dynamics)", per_wheel=True))
    SIGNALS = (Signal("beta_sigma", "rad", "standard deviation of the sideslip"),
               Signal("c_front", "N/rad", "front axle cornering stiffness"),
               Signal("c_rear", "N/rad", "rear axle cornering stiffness"),
               Signal("c_front_sigma", "N/rad", "its standard deviation"),
               Signal("c_rear_sigma", "N/rad", "its standard deviation"),
               Signal("vx", "m/s", "forward speed the model ran at"))

    def __init__(self, options: EkfTyreForceOptions | None = None):
        self.options = options if options is not None else self.Options()
        self.rate_hz = self.options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        o, cal = self.options, ctx.calibration
        self._model = EstimationModel.from_calibration(o.model, cal, o.aligning_moment)
        self._planar = PlanarParams.from_calibration(cal)
        self._tyre = MagicFormula.from_params(cal.tyre.params, cal.vehicle.wheel.mu_test)
        # the vehicle file's wheel radius: on evoque_ev seed 004's loaded radius r_l (Table I)
        self._wheel_radius = cal.vehicle.wheel.rolling_radius
        self._brake = np.asarray(cal.vehicle.brake.gains, float)
        self._dt = ctx.period
        self._friction = cal.friction
        c = np.asarray(cal.tyre.cornering_stiffness, float)
        self._nominal = np.array([c[0] + c[1], c[2] + c[3]])
        per_step = ctx.period / SEED_PERIOD
        walk = (o.stiffness_walk * self._nominal) ** 2 * ctx.period
        self._rows = np.arange(N_MEASUREMENT if o.lateral_acceleration else N_MEASUREMENT - 1)
        kf = StiffnessEKF(dim_x=N_STATE, dim_z=self._rows.size)
        kf.x = np.zeros((N_STATE, 1))
        kf.x[CF:, 0] = self._nominal
        kf.P = np.diag(np.r_[0.01, 0.01, math.radians(1.0) ** 2, 1.0, 1.0, (o.stiffness_sigma0 * self._nominal) ** 2])
        kf.Q = np.diag(np.r_[np.array([o.q_yaw_rate, o.q_yaw, math.radians(1.0) ** 2 * o.q_sideslip_deg2,
                                       o.q_position, o.q_position]) * per_step, walk])
        kf.R = np.diag(np.array([o.wheel_speed_sigma ** 2] * 4 + [o.yaw_rate_sigma ** 2, o.ay_sigma ** 2])[self._rows])
        self._kf = kf
        self._vx: float | None = None
        self._h_at: tuple = (None, None)

    def _forward_speed(self, sensors, inputs, ax: float, beta: float) -> float:
        """vx [m/s]: the chain's estimate if bound, else the IMU integration (module docstring)."""
        vx_in = inputs.get("vx")
        if vx_in is not None and np.isfinite(vx_in):
            self._vx = float(vx_in)
            return self._vx
        r = sensors.yaw_rate
        wheels = float(np.mean(cg_speed_from_wheels(sensors.wheel_speed * self._planar.radius, 0.0, r,
                                                    sensors.steer, self._planar.wheel_xy)))
        if self._vx is None:
            self._vx = wheels
        self._vx += self._dt * (ax + r * self._vx * beta + (wheels - self._vx) / self.options.speed_tau)
        return self._vx

    def _longitudinal_forces(self, sensors, ax: float, ay: float) -> np.ndarray:
        """Per-wheel Fx [N] from I_w omega_dot = T - k_brk p - r_l Fx - M_rr (open loop)."""
        rolling = (self._tyre.rolling_resistance_torque(wheel_loads(ax, ay, self._planar))
                   if self.options.rolling_resistance else 0.0)
        resisting = resisting_torque(self._brake, sensors.brake_pressure, rolling, sensors.wheel_speed)
        return wheel_longitudinal_force(sensors.motor_torque, resisting, sensors.wheel_accel,
                                        self._planar.wheel_inertia, self._wheel_radius)

    def update(self, t, sensors, inputs, last_command):
        o, kf, p = self.options, self._kf, self._planar
        ax = longitudinal_acceleration(sensors.ax, p.pitch_gradient)
        ay = lateral_acceleration(sensors.ay, p.roll_gradient)
        beta = float(kf.x[BETA, 0])
        vx = self._forward_speed(sensors, inputs, ax, beta)
        fx = self._longitudinal_forces(sensors, ax, ay)
        # the yaw moment of torque vectoring and brake steering, small steer angles: from the
        # wheel torques alone (not the open-loop Fx, whose wheel-acceleration term is noise
        # here), zero when left and right torques are equal
        wheel_torque = sensors.motor_torque - self._brake * sensors.brake_pressure
        mz_x = -float(self._planar.wheel_xy[:, 1] @ wheel_torque) / self._wheel_radius
        u = np.array([float(np.mean(sensors.steer[:2])), vx / max(math.cos(beta), 0.5), ax, ay,
                      float(np.mean(sensors.steer[2:])), mz_x,
                      float(np.mean(self._friction(inputs.get("mu"))))])
        kf.predict_model(u, self._model, self._dt)
        if vx >= o.min_speed:
            z = np.r_[sensors.wheel_speed * p.radius, sensors.yaw_rate, ay][self._rows]
            kf.update(z.reshape(-1, 1), self._measurement_jacobian, self._measurement, args=(u,), hx_args=(u,))
        lo, hi = o.stiffness_range
        kf.x[CF:, 0] = np.clip(kf.x[CF:, 0], lo * self._nominal, hi * self._nominal)
        x = kf.x[:, 0]
        fyf, fyr, _, _ = self._model.forces(x, u, self._model.params)
        sd = np.sqrt(np.maximum(np.diag(kf.P), 0.0))
        return {"beta": float(x[BETA]), "vy": vx * math.tan(float(x[BETA])), "fy_front": float(fyf), "fy_rear": float(fyr),
                "fx": fx,
                "beta_sigma": float(sd[BETA]), "c_front": float(x[CF]), "c_rear": float(x[CR]),
                "c_front_sigma": float(sd[CF]), "c_rear_sigma": float(sd[CR]), "vx": vx}

    def _measurement_jacobian(self, state: np.ndarray, u: np.ndarray) -> np.ndarray:
        """H at ``state``; h there comes from the same batched call (filterpy's update asks for
        H, then h, at the same state)."""
        jac, h = central_difference(measurement, state[:, 0], u, self._model, scale=STATE_SCALE,
                                    batched=True, with_value=True)
        self._h_at = (state.copy(), h[self._rows].reshape(-1, 1))
        return jac[self._rows]

    def _measurement(self, state: np.ndarray, u: np.ndarray) -> np.ndarray:
        at, h = self._h_at
        if np.array_equal(at, state):
            return h
        return measurement(state[:, 0], u, self._model)[self._rows].reshape(-1, 1)
