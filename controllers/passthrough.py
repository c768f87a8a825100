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


class CommandFromDriver:
    """What a layer that accepts a DriverDemand directly starts from: an ActuatorCommand as
    it is, a DriverDemand as the pass-through's command (:func:`driver_command`) for the
    context's vehicle (its driven wheels' shares and steering ratio)."""

    def __init__(self, ctx: PluginContext):
        self.share, self.steering_ratio = driven_share(ctx), ctx.vehicle.steering.ratio

    def __call__(self, upstream: ActuatorCommand | DriverDemand) -> ActuatorCommand:
        if isinstance(upstream, DriverDemand):
            return driver_command(upstream, self.share, self.steering_ratio)
        return upstream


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

    def reset(self, ctx: PluginContext) -> None:
        self._command = CommandFromDriver(ctx)

    def update(self, t, sensors, inputs, upstream: DriverDemand, demand: DriverDemand):
        return self._command(upstream), {}
