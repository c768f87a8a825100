"""Even allocation: total Fx shared by the driven wheels, a yaw moment as a left/right split.

With shares w_i (equal, or by static axle load, over the driven wheels) and the wheels'
lateral positions y_i, the longitudinal forces

    F_i = w_i Fx - y_i Mz / sum_j y_j^2        (driven wheels; sum over the driven wheels)

are the least-squares change from the shares that yields the yaw moment -sum y_i F_i = Mz
(body frame, small steer angles). Torques T_i = R F_i (R the nominal rolling radius),
clipped to the demand's per-wheel bounds and the motors' peak torques (motoring and
regenerative); the driver's brake pressure goes to all four wheels, the steer angles pass
through.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vehsim.ecu_api import ActuatorCommand, ChassisDemand, PluginContext, RateOptions, Signal, param


@dataclass(frozen=True, kw_only=True)
class EvenOptions(RateOptions):
    split: str = param("equal", choices=("equal", "static_load"),
                       doc="Fx shares: equal over the driven wheels, or by their static loads")


class EvenAllocation:
    """Chassis demand -> wheel torques by fixed shares plus a left/right yaw-moment split."""

    Options = EvenOptions
    INPUTS = ()
    SIGNALS = (Signal("fx_wheel", "N", "longitudinal force asked of each wheel", per_wheel=True),)
    ACCEPTS = (ChassisDemand,)
    PRODUCES = ActuatorCommand

    def __init__(self, options: EvenOptions = EvenOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        v = ctx.vehicle
        driven = v.motor.wheel_mask
        weight = driven * (v.static_wheel_loads if self.options.split == "static_load" else 1.0)
        self._share = weight / weight.sum()
        y = v.wheel_xy[:, 1] * driven
        self._yaw_arm = y / float(np.sum(y * y)) if np.any(y) else np.zeros(4)
        self._radius = v.wheel.rolling_radius
        self._t_max = driven * v.motor.max_torque * v.motor.gear_ratio
        self._t_min = -driven * v.motor.regen_torque * v.motor.gear_ratio

    def update(self, t, sensors, inputs, upstream: ChassisDemand, demand):
        fx = self._share * upstream.fx - self._yaw_arm * upstream.mz
        lo = np.maximum(self._t_min, upstream.torque_min)
        hi = np.minimum(self._t_max, upstream.torque_max)
        torque = np.minimum(np.maximum(fx * self._radius, lo), hi)
        return ActuatorCommand(torque=torque, brake_pressure=np.full(4, upstream.brake_pressure),
                               steer_front=upstream.steer_front, steer_rear=upstream.steer_rear), {"fx_wheel": fx}
