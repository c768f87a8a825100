"""Wheel slip per wheel from a vehicle-speed estimate: the first estimate that consumes another.

For each wheel, its ground speed V_i from the speed estimate and the measured yaw rate and
steer (vy ~ 0), and its circumferential speed r omega_i from the measured wheel speed and
the tyre's calibrated radius (times a learned radius scale, when a speed estimator publishes
one: ``radius_scale``, optional):

    kappa_i = (r omega_i - V_i) / max(|V_i|, epsilon)              the ISO slip (as the plant's)
    slip_i  = (r omega_i - V_i) / max(|r omega_i|, |V_i|, epsilon)  seed 002 eq 2.15, in [-1, 1]

``kappa`` is what the plant records as truth (``kappa_<w>``); ``slip`` is the bounded form
slip controllers use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.common.wheel import SLIP_EPSILON, slip_ratio, wheel_ground_speed
from vehsim.ecu_api import Input, PluginContext, RateOptions, Signal, param


@dataclass(frozen=True, kw_only=True)
class WheelSlipOptions(RateOptions):
    epsilon: float = param(SLIP_EPSILON, unit="m/s", lo=1e-4, hi=10.0,
                           doc="smallest denominator (eq 2.15's epsilon)")


class WheelSlip:
    """Longitudinal slip of each wheel from the speed estimate it consumes (``vx``)."""

    Options = WheelSlipOptions
    INPUTS = (Input("vx", "m/s", "CG forward speed estimate"),
              Input("radius_scale", "-", "learned tyre radius / calibration radius (default 1)",
                    optional=True))
    OUTPUTS = (Signal("kappa", "-", "ISO slip (r omega - V) / |V|", per_wheel=True),
               Signal("slip", "-", "seed 002 eq 2.15 slip, in [-1, 1]", per_wheel=True))
    SIGNALS = ()

    def __init__(self, options: WheelSlipOptions = WheelSlipOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        self._radius = np.asarray(ctx.calibration.tyre.rolling_radius, float)
        self._xy = ctx.calibration.wheel_xy

    def update(self, t, sensors, inputs, last_command):
        eps = self.options.epsilon
        ground = wheel_ground_speed(inputs["vx"], 0.0, sensors.yaw_rate, sensors.steer, self._xy)
        circ = sensors.wheel_speed * self._radius * inputs.get("radius_scale", 1.0)
        kappa = (circ - ground) / np.maximum(np.abs(ground), eps)
        return {"kappa": kappa, "slip": slip_ratio(sensors.wheel_speed, self._radius, ground, eps)}
