"""Pass-through controller: the driver's demand straight to the actuators.

Front road-wheel angle = steering-wheel angle / steering ratio (parallel steer, no rear
steer); the torque demand shared equally by the driven wheels; the brake pressure to all
four wheels. It is the baseline of every controller study: the car as the driver drives it.
"""

from __future__ import annotations

import numpy as np

from vehsim.ecu_api import ActuatorCommand, DriverDemand, PluginContext, RateOptions

_ONES = np.ones(4)


def driver_command(demand: DriverDemand, share: np.ndarray, steering_ratio: float) -> ActuatorCommand:
    """The pass-through's command for ``demand``: the torque [N m] by ``share`` (4,) of the
    driven wheels, the brake pressure [bar] to all four, the front road-wheel angle = steering-
    wheel angle / ``steering_ratio``. Layers that accept a DriverDemand directly (the
    traction controllers) start from it, saving a layer per tick."""
    return ActuatorCommand(torque=demand.torque * share, brake_pressure=demand.brake_pressure * _ONES,
                           steer_front=demand.steering_wheel_angle / steering_ratio, steer_rear=0.0)


def driven_share(ctx: PluginContext) -> np.ndarray:
    """Each wheel's share of the torque demand (4,): equal over the driven wheels."""
    driven = ctx.vehicle.motor.wheel_mask
    return driven / driven.sum()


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
        self._share = driven_share(ctx)
        self._ratio = ctx.vehicle.steering.ratio

    def update(self, t, sensors, inputs, upstream: DriverDemand, demand: DriverDemand):
        return driver_command(upstream, self._share, self._ratio), {}
