"""What the three friction estimators share as ECU plug-ins: options, inputs and outputs, the
operating point of each tick, the excitation hold and the published estimate.

Inputs (bound in the stack): ``vx`` [m/s] the CG's forward speed and ``kappa`` (4,) [-] the
wheels' ISO slip (the speed and slip estimators of the chain), optionally ``vy`` [m/s] the
CG's lateral velocity (a sideslip estimator). Without ``vy`` the estimator keeps its own, the
complementary filter of :mod:`.lateral` (kinematics at high frequency, the rear axle on its
linear cornering stiffness at low frequency), recorded as ``vy``. Measured: ax, ay, yaw rate,
steer, wheel accelerations, motor torques, brake pressures. Model: the ECU's vehicle file and
``.tir`` (:mod:`.model`), friction scaled by mu.

Published: ``mu`` (4,) and ``mu_sigma`` (4,), its standard deviation, clipped to
[mu_min, mu_max].

Hold. In the tyre's linear range the force does not depend on mu and an estimate would drift
with the model errors, so a wheel is held (keeps its estimate and variance) while its
excitation is below ``excitation_min``. The excitation (recorded) is the utilisation of the
estimated friction: the friction the wheel is seen to use (:func:`.model.used_friction`: its
longitudinal force as its own dynamics measure it and its load share of m a_y, over Fz) over
mu_estimate; model-free but for the scale, so a road slipperier than the estimate shows as a
high utilisation before the estimate knows it. Below ``min_speed`` no filter is updated at all (slips mean nothing near
a standstill, and Sage-Husa would learn their noise).

Noise. The channels' noise grows with the tyre's local stiffness times the uncertainty of the
slip and slip-angle inputs (:func:`.model.noise_sigma`), so the filters lean on a wheel where
its force says something about mu.

Floor. A road has at least the friction a wheel is seen to use: the estimate never falls
below the wheel's used friction (its force over its load, low-passed over
``used_friction_tau``) minus ``used_friction_margin``. Without that floor the filters can
explain a moderately used tyre by a saturated one on a slippery road with a larger slip, and
follow the force down (measured: mu 0.8 estimated at 0.05 while accelerating at 0.4 g).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.estimators.friction.filters import FilterSettings, Measurement
from controllers.estimators.friction.lateral import RearAxle, lateral_velocity_step
from controllers.estimators.friction.model import (FrictionModel, NoiseModel, measured_longitudinal_force,
                                                   operating_point, used_friction)
from vehsim.ecu_api import ConfigError, Input, PluginContext, RateOptions, Signal, param


@dataclass(frozen=True, kw_only=True)
class FrictionOptions(RateOptions):
    mu_initial: float = param(0.6, unit="-", lo=0.05, hi=2.0, doc="initial estimate of every wheel")
    mu_sigma0: float = param(0.15, unit="-", lo=1e-3, hi=2.0,
                             doc="initial standard deviation (also the cap of the variance while held)")
    mu_walk: float = param(0.3, unit="1/sqrt(s)", lo=0.0, hi=10.0, doc="random-walk std of mu (eq 11's Q)")
    mu_min: float = param(0.05, unit="-", lo=0.0, hi=1.0, doc="lower end of the physical range")
    mu_max: float = param(1.3, unit="-", lo=0.1, hi=3.0, doc="upper end of the physical range")
    accel_sigma: float = param(0.3, unit="m/s^2", lo=1e-4, hi=100.0,
                               doc="noise of ax and ay: sensor and model (drag, grade, roll)")
    wheel_accel_sigma: float = param(20.0, unit="rad/s^2", lo=1e-3, hi=1e4,
                                     doc="noise of a wheel's angular acceleration (sensor and torque model)")
    yaw_rate_sigma: float = param(0.005, unit="rad/s", lo=1e-6, hi=10.0,
                                  doc="noise of the yaw rate predicted one period ahead")
    side_difference_sigma: float = param(0.3, unit="-", lo=1e-3, hi=10.0,
                                         doc="std of the virtual left-right measurements (eq 13)")
    slip_sigma: float = param(0.005, unit="-", lo=0.0, hi=1.0,
                              doc="std of each wheel's slip estimate beyond the speed error's share")
    speed_sigma: float = param(0.05, unit="m/s", lo=0.0, hi=10.0,
                               doc="std of the speed estimate: a slip error of speed_sigma / vx")
    slip_angle_sigma: float = param(0.005, unit="rad", lo=0.0, hi=1.0,
                                    doc="std of each slip angle (the lateral velocity's error / vx)")
    excitation_min: float = param(0.15, unit="-", lo=0.0, hi=2.0,
                                  doc="below this utilisation of the estimated friction a wheel's estimate is held")
    used_friction_tau: float = param(0.1, unit="s", lo=1e-3, hi=10.0,
                                     doc="low-pass of the friction each wheel is seen to use (the estimate's floor)")
    used_friction_margin: float = param(0.05, unit="-", lo=0.0, hi=1.0,
                                        doc="the floor is the used friction minus this (its noise)")
    min_speed: float = param(3.0, unit="m/s", lo=0.0, hi=100.0, doc="below this speed no filter updates (slips mean nothing near a standstill)")
    vy_tau: float = param(0.5, unit="s", lo=1e-3, hi=100.0,
                          doc="crossover of the own lateral-velocity filter (without a vy input)")

    def validate(self, source, prefix):
        if not self.mu_min < self.mu_initial < self.mu_max:
            raise ConfigError(source, f"{prefix}.mu_initial", self.mu_initial,
                              f"inside (mu_min, mu_max) = ({self.mu_min}, {self.mu_max})")

    def settings(self, measurements: str, adaptive: bool = False, forgetting: float = 0.98,
                 r_floor: float = 0.01, r_ceiling: float = 1e4) -> FilterSettings:
        """One filter's settings from these options."""
        noise = NoiseModel(self.accel_sigma, self.wheel_accel_sigma, self.yaw_rate_sigma, self.side_difference_sigma,
                           self.slip_sigma, self.speed_sigma, self.slip_angle_sigma)
        return FilterSettings(measurements, noise, self.mu_walk, self.mu_sigma0, self.mu_min, self.mu_max,
                              adaptive, forgetting, r_floor, r_ceiling)


@dataclass(frozen=True, kw_only=True)
class SageHusaOptions(FrictionOptions):
    forgetting: float = param(0.98, unit="-", lo=0.95, hi=0.995, doc="Sage-Husa forgetting factor b (eq 15)")
    r_floor: float = param(0.25, unit="-", lo=1e-6, hi=1.0,
                           doc="smallest eigenvalue of R, in units of the nominal noise variance")
    r_ceiling: float = param(1e4, unit="-", lo=1.0, hi=1e8,
                             doc="largest eigenvalue of R, in units of the nominal noise variance")

    def adaptive_settings(self, measurements: str) -> FilterSettings:
        """The settings of a Sage-Husa AUKF on ``measurements``."""
        return self.settings(measurements, True, self.forgetting, self.r_floor, self.r_ceiling)


MU_OUTPUTS = (Signal("mu", "-", "road friction under each wheel", per_wheel=True),)
COMMON_SIGNALS = (
    Signal("mu_sigma", "-", "standard deviation of the friction estimate", per_wheel=True),
    Signal("excitation", "-", "utilisation of the estimated friction (measured Fx, load share of m ay)",
           per_wheel=True),
    Signal("held", "-", "1 while the wheel's estimate is held (low excitation or speed)", per_wheel=True),
    Signal("vy", "m/s", "lateral velocity the slip angles use"),
    Signal("used_friction", "-", "friction each wheel is seen to use (low-passed; the estimate's floor + margin)",
           per_wheel=True),
)


class FrictionEstimator:
    """Base of the friction plug-ins: subclasses build their filter in ``_build``, run it in
    ``_step(measurement)`` and report their own signals in ``_signals()``."""

    Options = FrictionOptions
    INPUTS = (Input("vx", "m/s", "CG forward speed estimate"),
              Input("kappa", "-", "ISO slip estimate of each wheel", per_wheel=True),
              Input("vy", "m/s", "CG lateral velocity estimate (default: the estimator's own)", optional=True))
    OUTPUTS = MU_OUTPUTS
    SIGNALS = COMMON_SIGNALS

    def __init__(self, options: FrictionOptions | None = None):
        self.options = options if options is not None else self.Options()
        self.rate_hz = self.options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        self._model = FrictionModel.from_calibration(ctx.calibration)
        self._axle = RearAxle.from_calibration(ctx.calibration)
        self._period = ctx.period
        self._vy = 0.0
        self._yaw_prev = None
        self._used = np.zeros(4)   # low-passed friction each wheel uses [-]
        self._build(ctx)

    def update(self, t, sensors, inputs, last_command):
        o = self.options
        vx = inputs["vx"]
        if not np.isfinite(vx):
            vx = 0.0
        if "vy" in inputs:
            self._vy = inputs["vy"]
        else:
            self._vy = lateral_velocity_step(self._vy, vx, sensors.ay, sensors.yaw_rate, self._period, o.vy_tau,
                                             self._axle)
        kappa = inputs["kappa"]
        kappa[~np.isfinite(kappa)] = 0.0          # before the slip estimator's first update
        yaw_prev = sensors.yaw_rate if self._yaw_prev is None else self._yaw_prev
        self._yaw_prev = sensors.yaw_rate
        op = operating_point(sensors, self._model, vx, self._vy, kappa, yaw_prev, self._period)
        used = used_friction(measured_longitudinal_force(op, self._model), op, self._model)
        exc = used / np.maximum(self.estimate(), 1e-3)     # the utilisation of the estimated friction
        self._used += (used - self._used) * min(self._period / o.used_friction_tau, 1.0)
        floor = np.minimum(self._used - o.used_friction_margin, o.mu_max)
        slow = vx < o.min_speed
        held = (exc < o.excitation_min) | slow
        if not slow:     # slip and slip angles mean nothing near a standstill: no update at all
            self._step(Measurement(op, held, floor))
        return {"mu": self.estimate(), "mu_sigma": np.sqrt(np.maximum(self.variance(), 0.0)), "excitation": exc,
                "held": held.astype(float), "vy": self._vy,
                "used_friction": self._used.copy(), **self._signals()}

    # ---- what a subclass provides ------------------------------------------------------
    def _build(self, ctx: PluginContext) -> None:
        raise NotImplementedError

    def _step(self, meas: Measurement) -> None:
        raise NotImplementedError

    def _signals(self) -> dict:
        return {}

    def estimate(self) -> np.ndarray:
        """The friction estimate (4,)."""
        raise NotImplementedError

    def variance(self) -> np.ndarray:
        """The variances of the friction estimate (4,)."""
        raise NotImplementedError
