"""Plug-ins used by the tests (named in scenarios as 'plugins_for_tests:ClassName')."""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from vehsim.ecu_api import (ActuatorCommand, ChassisDemand, DriverDemand, Input, RateOptions,
                            SensorFrame, Signal, param)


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


@dataclass(frozen=True, kw_only=True)
class TorqueOptions(TimedOptions):
    value: float = param(math.nan, unit="N m", finite=False, doc="the torque commanded from ``at`` on (NaN, inf "
                                                   "or finite; a TOML float may be nan or inf)")
    wheels: int = param(4, lo=0, hi=8, doc="length of the torque array")


class NanTorque(_Layer):
    """Commands ``value`` (NaN by default) on ``wheels`` wheels from ``at`` on: the stack must
    refuse a non-finite or misshapen command; a huge finite one must make the plant diverge."""

    Options = TorqueOptions

    def __init__(self, options: TorqueOptions = TorqueOptions()):
        self.rate_hz, self.options = options.rate_hz, options

    def update(self, t, sensors, inputs, upstream, demand):
        o = self.options
        return ActuatorCommand(torque=np.full(o.wheels, o.value if t >= o.at else 0.0)), {}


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


# ---- plug-ins that misbehave outside update(), or do what a plug-in must not -----------------

@dataclass(frozen=True, kw_only=True)
class FaultOptions(TimedOptions):
    fault: str = param("raise", choices=("raise", "none", "exit", "interrupt", "sleep", "spin",
                                         "sleep_catching", "nan", "string"),
                       doc="what update() does from ``at`` on")
    where: str = param("update", choices=("init", "reset", "update"), doc="where the fault is")


def _misbehave(fault: str) -> None:
    if fault == "raise":
        raise RuntimeError("plug-in exploded on purpose")
    if fault == "exit":
        sys.exit(3)
    if fault == "interrupt":
        raise KeyboardInterrupt
    if fault == "sleep":
        time.sleep(3600.0)
    if fault == "spin":
        while True:         # pure Python: interrupted at a bytecode boundary
            pass
    if fault == "sleep_catching":
        while True:         # what "except Exception" catches does not include the timeout
            try:
                time.sleep(3600.0)
            except Exception:
                pass


class _Misbehaving:
    """Builds and resets as ``FaultOptions.where`` says: misbehaving in __init__ or reset."""

    def __init__(self, options: FaultOptions = FaultOptions()):
        self.rate_hz, self.options = options.rate_hz, options
        if options.where == "init":
            _misbehave(options.fault)

    def reset(self, ctx):
        if self.options.where == "reset":
            _misbehave(self.options.fault)


class Faulty(_Misbehaving):
    """An estimator (publishes ``x`` = t) that misbehaves as ``fault`` says in __init__,
    reset or update (from ``at`` on); in update, ``none`` returns None."""

    Options = FaultOptions
    INPUTS = ()
    OUTPUTS = (Signal("x", "s", "the time of the update"),)
    SIGNALS = ()

    def update(self, t, sensors, inputs, last_command):
        o = self.options
        if o.where == "update" and t >= o.at:
            if o.fault == "none":
                return None
            _misbehave(o.fault)
        return {"x": t}


class FaultyLayer(_Layer):
    """A layer commanding zero torque that misbehaves in update from ``at`` on (``fault`` as
    :class:`Faulty`; ``string``: a steer angle that is not a number)."""

    Options = FaultOptions

    def __init__(self, options: FaultOptions = FaultOptions()):
        self.rate_hz, self.options = options.rate_hz, options

    def update(self, t, sensors, inputs, upstream, demand):
        if t >= self.options.at:
            if self.options.fault == "string":
                return ActuatorCommand(steer_front="left"), {}
            _misbehave(self.options.fault)
        return ActuatorCommand(), {}


class NanBound:
    """An upper controller whose torque bound is NaN from ``at`` on (over even_allocation)."""

    Options = TimedOptions
    INPUTS = ()
    SIGNALS = ()
    ACCEPTS = (DriverDemand,)
    PRODUCES = ChassisDemand

    def __init__(self, options: TimedOptions = TimedOptions()):
        self.rate_hz, self.at = options.rate_hz, options.at

    def reset(self, ctx):
        pass

    def update(self, t, sensors, inputs, upstream, demand):
        bound = np.array([math.inf, math.inf, math.nan if t >= self.at else math.inf, math.inf])
        return ChassisDemand(torque_max=bound), {}


@dataclass(frozen=True, kw_only=True)
class BadRateOptions:
    rate: str = param("fast", choices=("fast", "zero", "nan", "inf", "negative", "missing", "odd"),
                      doc="the rate_hz the plug-in declares: a string, 0, NaN, inf, -100 Hz, "
                          "none, 300 Hz (not a whole number of 1 ms steps)")


class BadRate:
    """A layer whose rate_hz is not one it can run at (its options do not declare one, so
    only the built plug-in can tell)."""

    Options = BadRateOptions
    INPUTS = ()
    SIGNALS = ()
    ACCEPTS = (DriverDemand,)
    PRODUCES = ActuatorCommand
    _RATES = {"fast": "fast", "zero": 0.0, "nan": math.nan, "inf": math.inf, "negative": -100.0,
              "odd": 300.0}

    def __init__(self, options: BadRateOptions = BadRateOptions()):
        if options.rate != "missing":
            self.rate_hz = self._RATES[options.rate]

    def reset(self, ctx):
        pass

    def update(self, t, sensors, inputs, upstream, demand):
        return ActuatorCommand(), {}


@dataclass(frozen=True, kw_only=True)
class LooseRateOptions:
    rate_hz: float = 100.0      # no range declared: the loader's own rate check must hold


class LooseRate(BadRate):
    Options = LooseRateOptions

    def __init__(self, options: LooseRateOptions = LooseRateOptions()):
        self.rate_hz = options.rate_hz


class FaultyDriver(_Misbehaving):
    """A driver asking nothing, that misbehaves as ``fault`` says; ``nan``: a NaN torque demand."""

    Options = FaultOptions

    def update(self, t, sensors):
        if self.options.where == "update" and t >= self.options.at:
            if self.options.fault == "nan":
                return DriverDemand(torque=math.nan)
            _misbehave(self.options.fault)
        return DriverDemand()


def not_a_class(**options):
    """A function a scenario might name as a plug-in: it must never be called."""
    open(os.environ["VEHSIM_TEST_MARKER"], "w").close()


class NotAPlugin:
    """A class without the plug-in protocol: it must never be instantiated."""

    def __init__(self, **options):
        open(os.environ["VEHSIM_TEST_MARKER"], "w").close()
