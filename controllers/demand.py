"""The driver's demand as a chassis demand: the top layer of a stack with allocation below.

Fx = total wheel torque / the nominal rolling radius, front road-wheel angle = steering-wheel
angle / steering ratio, no rear steer, no yaw moment, the brake pedal passed on. Over
``allocation.even`` with an equal split it commands what ``passthrough`` does.
"""

from __future__ import annotations

from vehsim.ecu_api import ChassisDemand, DriverDemand, PluginContext, RateOptions


class ChassisFromDriver:
    """Driver demand -> chassis demand (Fx, steer, brake), with no yaw moment of its own."""

    Options = RateOptions
    INPUTS = ()
    SIGNALS = ()
    ACCEPTS = (DriverDemand,)
    PRODUCES = ChassisDemand

    def __init__(self, options: RateOptions = RateOptions()):
        self.rate_hz = options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        self._radius = ctx.vehicle.wheel.rolling_radius
        self._ratio = ctx.vehicle.steering.ratio

    def update(self, t, sensors, inputs, upstream: DriverDemand, demand: DriverDemand):
        return ChassisDemand(fx=upstream.torque / self._radius,
                             steer_front=upstream.steering_wheel_angle / self._ratio,
                             brake_pressure=upstream.brake_pressure), {}
