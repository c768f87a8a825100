"""Plug-ins used by the tests (named in scenarios as 'plugins_for_tests:ClassName')."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehsim.ecu_api import (ActuatorCommand, DriverDemand, Input, RateOptions, SensorFrame, Signal,
                            param)


@dataclass(frozen=True, kw_only=True)
class TimedOptions(RateOptions):
    at: float = param(0.5, unit="s", lo=0.0, doc="when the plug-in misbehaves")


class _Layer:
    """A controller layer that takes the driver's demand and commands the actuators."""

    Options = TimedOptions
    INPUTS = ()
    SIGNALS = ()
    ACCEPTS = (DriverDemand,)
    PRODUCES = ActuatorCommand

    def reset(self, ctx):
        pass


class NanTorque(_Layer):
    """Commands NaN wheel torque from ``at`` on: the plant must diverge and be stopped."""

    def __init__(self, options: TimedOptions = TimedOptions()):
        self.rate_hz, self.t_nan = options.rate_hz, options.at

    def update(self, t, sensors, inputs, upstream, demand):
        value = math.nan if t >= self.t_nan else 0.0
        return ActuatorCommand(torque=np.full(4, value)), {}


@dataclass(frozen=True, kw_only=True)
class RaisesOptions(TimedOptions):
    at: float = param(0.3, unit="s", lo=0.0, doc="when the controller raises")


class Raises(_Layer):
    """A controller that fails at ``at``: the run must stop, marked failed, outputs kept."""

    Options = RaisesOptions

    def __init__(self, options: RaisesOptions = RaisesOptions()):
        self.rate_hz, self.t_fail = options.rate_hz, options.at

    def update(self, t, sensors, inputs, upstream, demand):
        if t >= self.t_fail:
            raise RuntimeError("controller exploded on purpose")
        return ActuatorCommand(), {}


class RecordingEstimator:
    """Records what it is given, and estimates speed from wheel speeds (an ECU-side signal)."""

    Options = RateOptions
    INPUTS = ()
    OUTPUTS = (Signal("speed", "m/s", "mean wheel speed x nominal radius"),)
    SIGNALS = ()

    def __init__(self, options: RateOptions = RateOptions(rate_hz=50.0)):
        self.rate_hz = options.rate_hz
        self.frames: list = []
        self.radius = 0.3

    def reset(self, ctx):
        self.radius = ctx.vehicle.wheel.rolling_radius
        self.period = ctx.period

    def update(self, t, sensors, inputs, last_command):
        assert isinstance(sensors, SensorFrame)
        self.frames.append(t)
        return {"speed": float(np.mean(sensors.wheel_speed)) * self.radius}


@dataclass(frozen=True, kw_only=True)
class MuGuessOptions(RateOptions):
    start: float = param(0.5, lo=0.0, hi=2.0)
    target: float = param(1.0, lo=0.0, hi=2.0)
    tau: float = param(0.5, unit="s", lo=0.01, hi=100.0)


class MuGuess:
    """A road-friction 'estimator' with a known answer, for the review tests: every wheel's
    mu_<w> relaxes from ``start`` to ``target`` with time constant ``tau`` [s] (no sensing)."""

    Options = MuGuessOptions
    INPUTS = ()
    OUTPUTS = tuple(Signal(f"mu_{w}", "-", "road friction") for w in ("fl", "fr", "rl", "rr"))
    SIGNALS = ()

    def __init__(self, options: MuGuessOptions = MuGuessOptions()):
        self.rate_hz, self.start, self.target, self.tau = options.rate_hz, options.start, options.target, options.tau

    def reset(self, ctx):
        pass

    def update(self, t, sensors, inputs, last_command):
        mu = self.target + (self.start - self.target) * math.exp(-t / self.tau)
        return {f"mu_{w}": mu for w in ("fl", "fr", "rl", "rr")}


@dataclass(frozen=True, kw_only=True)
class ScaleOptions(RateOptions):
    gain: float = param(2.0, lo=0.0, hi=10.0, doc="output = gain x input")


class Scale:
    """Publishes ``gain`` x its input ``x``: a consumer to build chains and cycles with."""

    Options = ScaleOptions
    INPUTS = (Input("x", "m/s", "any speed"),)
    OUTPUTS = (Signal("x", "m/s", "gain x input"),)
    SIGNALS = (Signal("seen", "m/s", "the input as read"),)

    def __init__(self, options: ScaleOptions = ScaleOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx):
        pass

    def update(self, t, sensors, inputs, last_command):
        x = inputs["x"]
        return {"x": self.options.gain * x, "seen": x}


class Freshness:
    """Records which sensor groups were fresh at each update, and the wheel speeds' sample time."""

    INPUTS = ()
    OUTPUTS = ()
    SIGNALS = (Signal("wheel_fresh", "-", "1 if wheel speeds sampled since the last update"),
               Signal("gnss_fresh", "-", "1 if a GNSS fix arrived since the last update"),
               Signal("wheel_stamp", "s", "time of the truth the wheel speeds measured"))

    def __init__(self, options: RateOptions = RateOptions()):
        self.rate_hz = options.rate_hz

    Options = RateOptions

    def reset(self, ctx):
        pass

    def update(self, t, sensors, inputs, last_command):
        return {"wheel_fresh": float(sensors.is_fresh("wheel_speed")),
                "gnss_fresh": float(sensors.is_fresh("gnss")),
                "wheel_stamp": sensors.sample_time("wheel_speed")}


class Undeclared:
    """Returns a value it did not declare: the stack must stop the run and say so."""

    Options = RateOptions
    INPUTS = ()
    OUTPUTS = (Signal("vx", "m/s"),)
    SIGNALS = ()

    def __init__(self, options: RateOptions = RateOptions()):
        self.rate_hz = options.rate_hz

    def reset(self, ctx):
        pass

    def update(self, t, sensors, inputs, last_command):
        return {"vx": 1.0, "surprise": 2.0}


class ScalarForWheels(Undeclared):
    """Returns one number for a per-wheel signal: the stack must refuse it."""

    OUTPUTS = (Signal("kappa", "-", per_wheel=True),)

    def update(self, t, sensors, inputs, last_command):
        return {"kappa": 0.1}


class ResetFails(Undeclared):
    """Raises at reset: the run must be a failed run at t = 0, not a crash."""

    def reset(self, ctx):
        raise ValueError("no calibration for this car")


class ThreeWheels(_Layer):
    """Commands torques for three wheels: the stack must refuse the command."""

    def __init__(self, options: TimedOptions = TimedOptions()):
        self.rate_hz = options.rate_hz

    def update(self, t, sensors, inputs, upstream, demand):
        return ActuatorCommand(torque=np.zeros(3)), {}
