"""A launch rig: the throttle held so that the driven wheels slip by a target ratio.

A test engineer measuring an estimator in a launch with, say, 20 % wheel slip cannot get it
from a fixed torque (past the tyre's friction peak the slip runs away). The rig closes the
loop on the test instrumentation's ground speed instead: the GNSS speed (as a VBOX gives it),
bridged between fixes and over the fix latency by integrating the accelerometer, against
the driven wheels' mean speed times the nominal radius:

    slip = (omega_bar R - V) / max(V, v_min),   torque = clip(kp e + ki integral(e), 0, max)

with e = slip_target - slip, from ``start`` to ``end``; no steering, no brake. It is a
plant-side test driver: the ECU under test gets GNSS only if its own options say so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehsim.config import from_mapping, param
from vehsim.ecu_api import DriverDemand, PluginContext, SensorFrame


@dataclass(frozen=True, kw_only=True)
class SlipHoldOptions:
    rate_hz: float = param(100.0, unit="Hz", lo=1.0, hi=10000.0)
    slip_target: float = param(0.2, unit="-", lo=0.0, hi=2.0, doc="driven wheels' mean slip to hold")
    start: float = param(0.5, unit="s", lo=0.0, doc="throttle on")
    end: float = param(math.inf, unit="s", lo=0.0, doc="throttle off")
    max_torque: float = param(4000.0, unit="N m", lo=0.0, doc="total wheel torque limit")
    kp: float = param(4000.0, unit="N m", lo=0.0, doc="torque per unit slip error")
    ki: float = param(20000.0, unit="N m/s", lo=0.0, doc="integral gain per unit slip error")
    v_min: float = param(1.0, unit="m/s", lo=0.05, hi=20.0, doc="smallest slip denominator")


class SlipHoldDriver:
    """Launch holding the driven wheels' slip at a target against the GNSS ground speed."""

    Options = SlipHoldOptions

    def __init__(self, options: SlipHoldOptions = SlipHoldOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    @classmethod
    def from_options(cls, options: dict, source=None, where="driver.options") -> SlipHoldDriver:
        return cls(from_mapping(SlipHoldOptions, options, source, where))

    def reset(self, ctx: PluginContext) -> None:
        self._driven = ctx.vehicle.motor.wheel_mask > 0
        self._radius = ctx.vehicle.wheel.rolling_radius
        self._period = ctx.period
        self._speed = 0.0           # ground speed: last fix + integrated acceleration
        self._fix_time = -math.inf
        self._integral = 0.0

    def _ground_speed(self, t: float, sensors: SensorFrame) -> float:
        fix = sensors.gnss
        if fix is None:
            if t > 1.0:
                raise ValueError("slip_hold driver has had no GNSS fix for 1 s: set "
                                 "sensors.gnss.enabled = true")
            return 0.0
        if fix.time > self._fix_time:      # a new fix: restart from it, bridge its latency
            self._fix_time = fix.time
            self._speed = math.hypot(fix.vx, fix.vy) + sensors.ax * max(t - fix.time, 0.0)
        else:
            self._speed += sensors.ax * self._period
        return max(self._speed, 0.0)

    def update(self, t: float, sensors: SensorFrame) -> DriverDemand:
        o = self.options
        v = self._ground_speed(t, sensors)
        if not o.start <= t < o.end:
            return DriverDemand()
        wheel = float(np.mean(sensors.wheel_speed[self._driven])) * self._radius
        error = o.slip_target - (wheel - v) / max(v, o.v_min)
        u = o.kp * error + o.ki * self._integral
        if 0.0 < u < o.max_torque or (u <= 0.0 < error) or (u >= o.max_torque > 0 > error):
            self._integral += error * self._period      # anti-windup: integrate off the limits
        return DriverDemand(torque=min(max(u, 0.0), o.max_torque))
