"""The open-loop test driver: steering, torque and brake from profiles of time."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehsim.config import from_mapping, param
from vehsim.drivers.speed_hold import SpeedHold, SpeedHoldOptions
from vehsim.ecu_api import DriverDemand, PluginContext, SensorFrame
from vehsim.profiles import Profile, profile_value


@dataclass(frozen=True, kw_only=True)
class OpenLoopOptions(SpeedHoldOptions):
    """Each channel is a profile or an array of profiles that add up."""

    steer: tuple[Profile, ...] = param((Profile(),), single=True, doc="steering-wheel angle [deg]")
    torque: tuple[Profile, ...] = param((Profile(),), single=True,
                                        doc="total wheel torque [N m], added to the PI output")
    brake: tuple[Profile, ...] = param((Profile(),), single=True, doc="brake pressure [bar]")


class OpenLoopDriver:
    """Steering-wheel angle, torque and brake from profiles; optional PI speed hold."""

    Options = OpenLoopOptions

    def __init__(self, options: OpenLoopOptions = OpenLoopOptions()):
        self.options = options
        self.rate_hz = options.rate_hz
        self._hold = SpeedHold(options)

    @classmethod
    def from_options(cls, options: dict, source=None, where="driver.options") -> "OpenLoopDriver":
        return cls(from_mapping(OpenLoopOptions, options, source, where))

    def reset(self, ctx: PluginContext) -> None:
        self._hold.reset(ctx)

    def update(self, t: float, sensors: SensorFrame) -> DriverDemand:
        o = self.options
        torque = profile_value(o.torque, t) + self._hold.torque(t, sensors)
        return DriverDemand(steering_wheel_angle=math.radians(profile_value(o.steer, t)),
                            torque=torque, brake_pressure=max(profile_value(o.brake, t), 0.0))
