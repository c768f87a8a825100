"""The PI speed hold every test driver shares, on the speedometer (mean wheel speed x the
nominal rolling radius), as a human test driver or a robot driver holds speed."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehsim.config import param
from vehsim.ecu_api import PluginContext, SensorFrame


@dataclass(frozen=True, kw_only=True)
class SpeedHoldOptions:
    """Options every driver shares: its rate and the PI speed hold."""

    rate_hz: float = param(100.0, unit="Hz", lo=1.0, hi=10000.0)
    speed_kph: float | None = param(None, unit="km/h", lo=0.0, hi=400.0,
                                    doc="PI speed hold target; omitted = no speed hold")
    speed_hold_until: float = param(math.inf, unit="s", lo=0.0, doc="release the speed hold at this time")
    speed_ramp_kph_s: float = param(0.0, unit="km/h/s", lo=-50.0, hi=50.0,
                                    doc="target speed changes at this rate from speed_ramp_start "
                                        "(a slowly increasing speed, e.g. ISO 4138)")
    speed_ramp_start: float = param(0.0, unit="s", lo=0.0)
    kp: float = param(400.0, unit="N m/(m/s)", lo=0.0, doc="PI proportional gain on speed error")
    ki: float = param(150.0, unit="N m/(m s^-1 s)", lo=0.0, doc="PI integral gain")
    max_torque: float = param(4000.0, unit="N m", lo=0.0, doc="PI output limit (total)")


def speedometer(sensors: SensorFrame, radius: float) -> float:
    """Displayed speed [m/s]: mean measured wheel speed times the nominal rolling radius."""
    return 0.25 * sum(sensors.wheel_speed.tolist()) * radius   # the sum of numpy's 4-value loop, faster


class SpeedHold:
    """PI speed hold on the speedometer with anti-windup (conditional integration)."""

    def __init__(self, options: SpeedHoldOptions):
        self.options = options
        self._integral = 0.0
        self._radius = 0.3
        self._period = 1.0 / options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        self._integral = 0.0
        self._radius = ctx.vehicle.wheel.rolling_radius
        self._period = ctx.period

    def speed(self, sensors: SensorFrame) -> float:
        return speedometer(sensors, self._radius)

    def torque(self, t: float, sensors: SensorFrame) -> float:
        """Total wheel torque [N m] of the hold at ``t`` (0 without a target or once released)."""
        o = self.options
        if o.speed_kph is None or t >= o.speed_hold_until:
            return 0.0
        target = o.speed_kph + o.speed_ramp_kph_s * max(t - o.speed_ramp_start, 0.0)
        error = max(target, 0.0) / 3.6 - self.speed(sensors)
        u = o.kp * error + o.ki * self._integral
        # Anti-windup: integrate only while the output is not saturated.
        if abs(u) < o.max_torque:
            self._integral += error * self._period
        return max(min(u, o.max_torque), -o.max_torque)
