"""Pass-through controller: the driver's demand straight to the actuators.

Front road-wheel angle = steering-wheel angle / steering ratio (parallel steer, no rear
steer); the torque demand shared equally by the driven wheels; the brake pressure to all
four wheels. It is the baseline of every controller study: the car as the driver drives it.
"""

from __future__ import annotations

import numpy as np

from vehsim.ecu_api import ActuatorCommand, DriverDemand, PluginContext, RateOptions


class PassThrough:
    """The driver's demand to the actuators unchanged: the uncontrolled car."""

    Options = RateOptions
    INPUTS = ()
    SIGNALS = ()
    ACCEPTS = (DriverDemand,)
    PRODUCES = ActuatorCommand

    def __init__(self, options: RateOptions = RateOptions()):
        self.rate_hz = options.rate_hz
        self._share = np.full(4, 0.25)
        self._ratio = 16.0

    def reset(self, ctx: PluginContext) -> None:
        driven = ctx.vehicle.motor.wheel_mask
        self._share = driven / driven.sum()
        self._ratio = ctx.vehicle.steering.ratio

    def update(self, t, sensors, inputs, upstream: DriverDemand, demand: DriverDemand):
        return ActuatorCommand(torque=upstream.torque * self._share,
                               brake_pressure=np.full(4, upstream.brake_pressure),
                               steer_front=upstream.steering_wheel_angle / self._ratio,
                               steer_rear=0.0), {}
