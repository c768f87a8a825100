"""The ECU contract: what drivers, estimators and controller layers receive and return.

This is the only vehsim module that ``controllers/`` imports (``tests/test_plugins.py``
checks it, by AST). Plug-ins see a :class:`SensorFrame` (measured signals with the noise, bias, rate
and latency of the sensor suite, and which of them are fresh this tick), the estimates they
declared as inputs, and, at reset, a :class:`PluginContext` with the ECU's own
:class:`Calibration` (its vehicle and tyre files, never the scenario's changes to the truth).
They never see MjData or the true state.

The stack (:mod:`vehsim.ecu_loop`) calls each plug-in at its own rate (a whole number of
physics steps)::

    demand      = driver.update(t, sensors)                                -> DriverDemand
    values      = estimator.update(t, sensors, inputs, last_command)       -> {name: value}
    output, log = layer.update(t, sensors, inputs, upstream, demand)       -> (output, {name: value})

Estimators run in dependency order; each returns its declared ``OUTPUTS`` (which other
plug-ins may consume) and internal ``SIGNALS``, recorded as ``est.<id>.<name>``. Controller
layers run top to bottom: the first gets the driver's :class:`DriverDemand` as ``upstream``,
each later one what the layer above produced (a :class:`ChassisDemand` between upper
controllers and allocation, an :class:`ActuatorCommand` from allocation on); the last layer
produces the :class:`ActuatorCommand` the actuators receive. A layer returns its output with
its internal log (as openpilot's controllers do), recorded as ``ctrl.<id>.<name>``.

A plug-in class declares::

    Options   frozen dataclass of param() fields (unit, range, doc), validated at load
    INPUTS    tuple of Input: estimates it consumes, bound in the scenario to "<id>.<output>"
    OUTPUTS   tuple of Signal (estimators): what it publishes
    SIGNALS   tuple of Signal: internal signals it records
    ACCEPTS, PRODUCES (controller layers): upstream types it takes, the type it returns

and is registered under the entry-point group ``vehsim.drivers``, ``vehsim.estimators`` or
``vehsim.controllers`` (or named in a scenario as ``package.module:Class``). Only such a
class is ever instantiated, at the start of a run; what it raises there or later, a call
that outlives its stage's ``call_timeout``, a rate it cannot run at and a demand or command
that is not finite make a failed run naming it (:mod:`vehsim.ecu_loop`).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol, runtime_checkable

import numpy as np

from vehsim.config import param
from vehsim.errors import ConfigError  # noqa: F401 (for plug-ins' options ``validate``)
from vehsim.vehicle import GRAVITY, WHEELS, VehicleSpec

__all__ = [
    "GRAVITY", "WHEELS", "SENSOR_GROUPS", "ActuatorCommand", "Calibration", "ChassisDemand", "ConfigError",
    "DriverDemand", "Estimator", "ControllerLayer", "Driver", "GnssFix", "Input", "Inputs",
    "PluginContext", "RateOptions", "SensorFrame", "Signal", "Track", "TyreData", "VehicleSpec",
    "param",
]

#: The sensor groups, in the order of :attr:`SensorFrame.fresh` and :attr:`SensorFrame.stamp`.
SENSOR_GROUPS = ("accel", "gyro", "wheel_speed", "steer", "motor_torque", "brake_pressure", "gnss")
_GROUP_INDEX = {g: i for i, g in enumerate(SENSOR_GROUPS)}


# ---- sensor frame --------------------------------------------------------------------------

@dataclass(frozen=True)
class GnssFix:
    """A GNSS fix: world position [m], world velocity [m/s], heading [rad], fix time [s]."""

    x: float
    y: float
    vx: float
    vy: float
    heading: float
    time: float


@dataclass(frozen=True, eq=False)
class SensorFrame:
    """Measured signals at time ``t`` [s]. Arrays are per wheel, order fl fr rl rr.

    accel: IMU specific force (a - g) in the IMU frame [m/s^2] (az = +9.81 at rest);
    gyro: IMU angular rate, roll/pitch/yaw rate [rad/s]; wheel_speed [rad/s];
    wheel_accel: wheel angular acceleration from successive wheel-speed samples [rad/s^2];
    steer: road-wheel steer angles [rad]; steering_wheel_angle [rad];
    motor_torque: motor torques at the wheels as the drives report them [N m];
    brake_pressure [bar]; gnss: the latest fix, or None without GNSS.

    Each group samples at its own rate and holds its value in between. ``fresh[g]`` is True
    when group g (order :data:`SENSOR_GROUPS`) took a new sample since the previous frame,
    ``stamp[g]`` the time [s] of the truth that sample measured (sample instant minus
    latency; NaN before the first sample).
    """

    t: float
    accel: np.ndarray
    gyro: np.ndarray
    wheel_speed: np.ndarray
    wheel_accel: np.ndarray
    steer: np.ndarray
    steering_wheel_angle: float
    motor_torque: np.ndarray
    brake_pressure: np.ndarray
    gnss: GnssFix | None = None
    fresh: np.ndarray = field(default_factory=lambda: np.ones(len(SENSOR_GROUPS), bool))
    stamp: np.ndarray = field(default_factory=lambda: np.zeros(len(SENSOR_GROUPS)))
    _values: np.ndarray | None = field(default=None, repr=False)  # the sensor.* vector

    @property
    def ax(self) -> float:
        return float(self.accel[0])

    @property
    def ay(self) -> float:
        return float(self.accel[1])

    @property
    def yaw_rate(self) -> float:
        return float(self.gyro[2])

    def is_fresh(self, group: str) -> bool:
        """True when ``group`` (one of :data:`SENSOR_GROUPS`) sampled since the last frame."""
        return bool(self.fresh[_GROUP_INDEX[group]])

    def sample_time(self, group: str) -> float:
        """Time [s] of the truth the latest sample of ``group`` measured (NaN: none yet)."""
        return float(self.stamp[_GROUP_INDEX[group]])


# ---- demands and commands ------------------------------------------------------------------

@dataclass(frozen=True)
class DriverDemand:
    """What the driver asks for: steering-wheel angle [rad], total wheel torque [N m]
    (negative = regenerative braking), brake pressure [bar]."""

    steering_wheel_angle: float = 0.0
    torque: float = 0.0
    brake_pressure: float = 0.0

    CHANNELS = ("steering_wheel_angle", "torque", "brake_pressure")
    UNITS = ("rad", "N m", "bar")

    def channels(self) -> tuple[tuple[str, ...], np.ndarray]:
        values = np.empty(len(self.CHANNELS))
        self.write(values)
        return self.CHANNELS, values

    def write(self, row: np.ndarray) -> None:
        """The channel values into ``row`` (order ``CHANNELS``), without an array per call."""
        row[0], row[1], row[2] = self.steering_wheel_angle, self.torque, self.brake_pressure


def _unbounded(value: float) -> np.ndarray:
    a = np.full(4, value)
    a.flags.writeable = False
    return a


# The default per-wheel bounds of every ChassisDemand: shared and read-only, so an upper layer
# that sets none allocates nothing per call (a layer builds one or two demands a tick).
_NO_MIN, _NO_MAX = _unbounded(-math.inf), _unbounded(math.inf)


@dataclass(frozen=True, eq=False)
class ChassisDemand:
    """What upper controllers ask of allocation (body frame, SI).

    fx: total longitudinal tyre force [N] (negative = braking); mz: additional yaw moment
    about the CG [N m] (+ counterclockwise seen from above); steer_front, steer_rear:
    road-wheel angles [rad] (+ to the left; rear ignored without 4WS); brake_pressure: the
    driver's friction-brake demand [bar] that allocation blends with regeneration;
    torque_min, torque_max (4,): per-wheel torque bounds [N m] a slip limiter may set
    (allocation never commands outside them).
    """

    fx: float = 0.0
    mz: float = 0.0
    steer_front: float = 0.0
    steer_rear: float = 0.0
    brake_pressure: float = 0.0
    torque_min: np.ndarray = field(default_factory=lambda: _NO_MIN)
    torque_max: np.ndarray = field(default_factory=lambda: _NO_MAX)

    CHANNELS = ("fx", "mz", "steer_front", "steer_rear", "brake_pressure")
    UNITS = ("N", "N m", "rad", "rad", "bar")

    def channels(self) -> tuple[tuple[str, ...], np.ndarray]:
        values = np.empty(len(self.CHANNELS))
        self.write(values)
        return self.CHANNELS, values

    def write(self, row: np.ndarray) -> None:
        """The channel values into ``row`` (order ``CHANNELS``)."""
        row[0], row[1], row[2], row[3], row[4] = (self.fx, self.mz, self.steer_front, self.steer_rear,
                                                  self.brake_pressure)


@dataclass(frozen=True, eq=False)
class ActuatorCommand:
    """What the actuators receive: wheel torques [N m] (4,), brake pressures [bar] (4,),
    road-wheel steer angles front and rear [rad] (rear ignored without 4WS)."""

    torque: np.ndarray = field(default_factory=lambda: np.zeros(4))
    brake_pressure: np.ndarray = field(default_factory=lambda: np.zeros(4))
    steer_front: float = 0.0
    steer_rear: float = 0.0

    CHANNELS = ("torque_fl", "torque_fr", "torque_rl", "torque_rr", "brake_fl", "brake_fr",
                "brake_rl", "brake_rr", "steer_front", "steer_rear")
    UNITS = ("N m",) * 4 + ("bar",) * 4 + ("rad", "rad")

    def channels(self) -> tuple[tuple[str, ...], np.ndarray]:
        """The ``cmd.*`` channel names and values."""
        values = np.empty(10)
        self.write(values)
        return self.CHANNELS, values

    def write(self, row: np.ndarray) -> None:
        """The channel values into ``row`` (order ``CHANNELS``)."""
        row[0:4], row[4:8] = self.torque, self.brake_pressure
        row[8], row[9] = self.steer_front, self.steer_rear


# ---- what a plug-in is given at reset -------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Track:
    """The course as a mission input: a reference path (N, 2) [m] (world x, y, in the
    direction of travel) and the cone centres (M, 2) [m], if any. Plant-side test drivers see
    it as a test driver sees the cones; ECU layers as a planner's output."""

    path: np.ndarray | None = None
    cones: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class TyreData:
    """The ECU's tyre data: its own ``.tir`` file and the data-sheet figures derived from it.

    ``params``: every resolved Magic Formula parameter by its .tir key (MFeval readTIR names,
    upper case; SI), for ECU-side tyre models. ``side``: the file's TYRESIDE. Figures at the
    static load of each wheel (order fl fr rl rr), zero slip and camber, nominal pressure:
    ``rolling_radius`` [m] (free-rolling effective radius at LONGVL), ``cornering_stiffness``
    [N/rad] (|dFy/dalpha|), ``slip_stiffness`` [N] (dFx/dkappa), ``pneumatic_trail`` [m]
    (-dMz/dFy).
    """

    name: str
    source: str
    params: Mapping[str, float]
    side: str
    unloaded_radius: float
    rolling_radius: np.ndarray
    cornering_stiffness: np.ndarray
    slip_stiffness: np.ndarray
    pneumatic_trail: np.ndarray


@dataclass(frozen=True, eq=False)
class Calibration:
    """What the ECU was calibrated with: its vehicle and tyre data (``[ecu]`` of a scenario;
    by default the plant's files as shipped, without the scenario's ``vehicle_set``), and
    where they came from (``sources``: human-readable, for metrics.json). ``road_mu``: the
    road friction the ECU was told (``[ecu] road_mu``, an oracle for studies that separate
    estimation from control), None when it was not told; :meth:`friction` is the one rule
    plug-ins follow. ``motor_faults``: the motor fault schedule the ECU is told (``[ecu]
    oracle_faults = true``, an oracle for studies that separate fault estimation from
    fault-tolerant control; empty when not told): (time [s], wheel index, eta [-]) events,
    :meth:`fault_factors` reads it."""

    vehicle: VehicleSpec
    tyre: TyreData
    sources: Mapping[str, str] = field(default_factory=dict)
    road_mu: float | None = None
    motor_faults: tuple[tuple[float, int, float], ...] = ()

    def fault_factors(self, t: float) -> np.ndarray:
        """The fault factors (4,) [-] of the told schedule at time ``t`` [s] (1: healthy)."""
        eta = np.ones(4)
        for time, wheel, value in self.motor_faults:
            if t >= time:
                eta[wheel] = value
        return eta

    def friction(self, estimate=None) -> np.ndarray:
        """The road friction under each wheel (4,) [-] a plug-in should use: its bound
        estimate when that is finite, else the calibration's ``road_mu``, else 1.0 (the
        tyre file's own friction, mu / mu_test = 1)."""
        if estimate is not None:
            mu = np.asarray(estimate, dtype=float)
            if np.all(np.isfinite(mu)):
                return np.broadcast_to(mu, (4,)).copy()
        return np.full(4, 1.0 if self.road_mu is None else self.road_mu)

    @property
    def wheel_xy(self) -> np.ndarray:
        """(4, 2) wheel-centre x, y from the CG [m]."""
        return self.vehicle.wheel_xy


@dataclass(frozen=True, eq=False)
class PluginContext:
    """Given to each plug-in at reset: its calibration data, its own period [s], the
    scenario seed (``rng()`` gives a generator of the plug-in's own), the course (``track``,
    its own copy, when the scenario has one) and its id.

    Drivers (plant side, the test driver) get the scenario's vehicle as ``calibration.vehicle``;
    estimators and controller layers get the ECU's calibration.
    """

    calibration: Calibration
    period: float
    seed: int
    track: Track | None = None
    id: str = ""

    @property
    def vehicle(self) -> VehicleSpec:
        return self.calibration.vehicle

    def rng(self) -> np.random.Generator:
        """A random generator of this plug-in's own: seeded by the scenario seed and the id,
        so two plug-ins never share a stream and a run stays reproducible."""
        return np.random.default_rng([self.seed, zlib.crc32(self.id.encode())])


# ---- declarations -------------------------------------------------------------------------

@dataclass(frozen=True)
class Signal:
    """A recorded value of a plug-in: its name, unit and meaning. ``per_wheel``: four values
    (an array of 4, order fl fr rl rr), recorded as ``<name>_fl`` ... ``<name>_rr``."""

    name: str
    unit: str
    doc: str = ""
    per_wheel: bool = False

    def channel_names(self) -> tuple[str, ...]:
        if self.per_wheel:
            return tuple(f"{self.name}_{w}" for w in WHEELS)
        return (self.name,)

    @property
    def size(self) -> int:
        return 4 if self.per_wheel else 1


@dataclass(frozen=True)
class Input:
    """An estimate a plug-in consumes: its local name, unit and meaning; bound in the scenario
    to another estimator's output (``inputs = {vx = "speed.vx"}``), or automatically to the
    only estimator that publishes an output of that name. ``optional`` inputs may stay unbound
    (``inputs.get(name, default)``)."""

    name: str
    unit: str
    doc: str = ""
    per_wheel: bool = False
    optional: bool = False


class Inputs:
    """The current values of a plug-in's bound inputs, by its own input names.

    ``inputs["vx"]`` is a float (a (4,) array for per-wheel inputs): the producer's latest
    output, NaN before its first update. Reading an unbound optional input raises KeyError;
    ``inputs.get(name, default)`` does not.
    """

    __slots__ = ("_bus", "_where")

    def __init__(self, bus: np.ndarray, where: Mapping[str, int | slice]):
        self._bus = bus
        self._where = dict(where)

    def __getitem__(self, name: str):
        w = self._where[name]
        if isinstance(w, slice):
            return self._bus[w].copy()
        return float(self._bus[w])

    def get(self, name: str, default: Any = None):
        return self[name] if name in self._where else default

    def __contains__(self, name: str) -> bool:
        return name in self._where

    def names(self) -> tuple[str, ...]:
        return tuple(self._where)


NO_INPUTS = Inputs(np.zeros(0), {})


# ---- protocols ----------------------------------------------------------------------------

@runtime_checkable
class Driver(Protocol):
    rate_hz: float

    def reset(self, ctx: PluginContext) -> None: ...

    def update(self, t: float, sensors: SensorFrame) -> DriverDemand: ...


@runtime_checkable
class Estimator(Protocol):
    rate_hz: float
    INPUTS: tuple[Input, ...]
    OUTPUTS: tuple[Signal, ...]
    SIGNALS: tuple[Signal, ...]

    def reset(self, ctx: PluginContext) -> None: ...

    def update(self, t: float, sensors: SensorFrame, inputs: Inputs,
               last_command: ActuatorCommand) -> Mapping[str, Any]: ...


@runtime_checkable
class ControllerLayer(Protocol):
    rate_hz: float
    INPUTS: tuple[Input, ...]
    SIGNALS: tuple[Signal, ...]
    ACCEPTS: tuple[type, ...]
    PRODUCES: type

    def reset(self, ctx: PluginContext) -> None: ...

    def update(self, t: float, sensors: SensorFrame, inputs: Inputs, upstream: Any,
               demand: DriverDemand) -> tuple[Any, Mapping[str, Any]]: ...


# ---- options ------------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class RateOptions:
    """The option every plug-in has: its update rate. Subclass it for a plug-in's options
    (fields made with :func:`param`: default, unit, range, doc; validated at load)."""

    rate_hz: float = param(100.0, unit="Hz", lo=0.1, hi=10000.0,
                           doc="update rate; its period must be a whole number of physics steps")
