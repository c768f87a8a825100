"""What the validation checks share: their result records, the manoeuvres and test drivers
they give the plant, and the plant runs.

Manoeuvres are defined once, by the scenario files (:func:`manoeuvre`: the recorded driver
outputs of a scenario run), and given both to the plant (through the :class:`ManoeuvreDriver`
plug-in at 1 kHz with the pass-through controller at 1 kHz) and to the 7-DOF model.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

import vehsim
from vehsim.paths import resolve_scenario
from vehsim.ecu_api import DriverDemand, PluginContext, SensorFrame, param
from vehsim.scenario import resolve_tyre
from vehsim.tyre.magic_formula import MagicFormulaTyre
from vehsim.tyre.models import TyreChoice
from vehsim.vehicle import VehicleSpec, load_vehicle


# ---------------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------------
@dataclass
class Row:
    """One compared figure: quantity, vehsim value, reference value, error, tolerance, pass."""

    quantity: str
    measured: float
    reference: float | str
    error: float | None
    tolerance: str
    passed: bool | None   # None: reported, not judged


@dataclass
class CheckResult:
    name: str
    reference: str
    tolerance: str
    passed: bool
    measured: dict[str, float] = field(default_factory=dict)
    rows: list[Row] = field(default_factory=list)
    plots: list[Path] = field(default_factory=list)
    notes: str = ""
    runtime: float = 0.0


def nrms(measured: np.ndarray, reference: np.ndarray) -> float:
    """RMS of the difference over the peak magnitude of the reference."""
    peak = float(np.max(np.abs(reference)))
    return float(np.sqrt(np.mean((measured - reference) ** 2)) / peak) if peak > 0 else math.inf


# ---------------------------------------------------------------------------------------------
# Manoeuvres: the scenario files are the one definition
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Manoeuvre:
    """Open-loop inputs of a manoeuvre, given both to the plant (``ManoeuvreDriver``) and to the
    reference models: time functions of the steering-wheel angle [deg], total wheel torque
    [N m] and brake pressure [bar]."""
    name: str
    description: str
    road: object
    mu: float
    speed_kph: float
    duration: float
    steer: Callable[[float], float] = lambda t: 0.0      # steering-wheel angle [deg]
    torque: Callable[[float], float] = lambda t: 0.0     # total wheel torque [N m]
    brake: Callable[[float], float] = lambda t: 0.0      # brake pressure [bar]
    window: tuple[float, float] | None = None            # compared time window [s]
    lateral: bool = True                                  # compare yaw rate, ay, beta
    vehicle: str = "seed000_ev"                           # models/vehicles/<name>.toml


@functools.lru_cache(maxsize=None)
def manoeuvre(name: str) -> Manoeuvre:
    """The manoeuvre of ``scenarios/<name>.toml`` as open-loop inputs: the scenario runs once as
    a user runs it (its own driver, e.g. the path follower on the ISO 3888-1 course or a PI
    speed hold, on the nominal car), and its recorded driver outputs (steering-wheel angle,
    torque demand, brake pressure; 1 kHz, linearly interpolated) are what both models receive.
    Lateral signals are compared unless the scenario never steers."""
    sc = vehsim.load_scenario(resolve_scenario(name), **{"output.rrd": False, "output.parquet": False})
    if sc.file.vehicle_set or sc.file.tyre != TyreChoice():
        # the replay runs the vehicle file as it is (and the 7-DOF is built from it)
        raise ValueError(f"{sc.source}: check 1 replays on the scenario's vehicle file without "
                         "vehicle_set or [tyre] overrides")
    res = vehsim.run(sc)
    if not res.ok:
        raise RuntimeError(f"scenario {name} failed: {res.failure}")
    t = res["t"]

    def trace(channel, scale=1.0):
        y = np.nan_to_num(res.channels.get(channel, np.zeros_like(t))) * scale
        return lambda tt: float(np.interp(tt, t, y))

    steer = trace("driver.steering_wheel_angle", 180.0 / math.pi)
    lateral = bool(np.any(np.abs(res["driver.steering_wheel_angle"]) > 1e-9))
    return Manoeuvre(name, sc.file.description, sc.file.road, float(sc.road.mu(res["x"][0], res["y"][0])),
                     sc.file.initial.speed_kph, sc.file.duration, steer, trace("driver.torque"),
                     trace("driver.brake_pressure"), lateral=lateral, vehicle=sc.file.vehicle)


# ---------------------------------------------------------------------------------------------
# Test drivers (plug-ins named "vehsim.validate.harness:<class>")
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class ManoeuvreOptions:
    name: str = param(doc="scenario whose recorded driver inputs are played (scenarios/<name>.toml)")
    rate_hz: float = param(1000.0, unit="Hz", lo=1.0, hi=10000.0)


class ManoeuvreDriver:
    """Plant-side test driver playing the open-loop inputs of :func:`manoeuvre` ``name``."""

    Options = ManoeuvreOptions

    def __init__(self, options: ManoeuvreOptions):
        self.m = manoeuvre(options.name)
        self.rate_hz = options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        pass

    def update(self, t: float, sensors: SensorFrame) -> DriverDemand:
        m = self.m
        return DriverDemand(steering_wheel_angle=math.radians(m.steer(t)), torque=m.torque(t),
                            brake_pressure=max(m.brake(t), 0.0))


@dataclass(frozen=True, kw_only=True)
class AccelerationOptions:
    torque: float = param(unit="N m", doc="total wheel torque at the end of the ramp")
    ramp_time: float = param(1.0, unit="s", lo=0.0, lo_open=True)
    power_slope: float = param(0.0, unit="W/(m/s)", doc="wheel power limit P = slope Vw + offset")
    power_offset: float = param(math.inf, unit="W", finite=False, doc="inf: no power limit")
    rate_hz: float = param(1000.0, unit="Hz", lo=1.0, hi=10000.0)


class AccelerationDriver:
    """Seed 002's launch: torque ramp to ``torque`` [N m] over ``ramp_time`` [s], optionally
    limited to the wheel power P = power_slope * Vw + power_offset [W] (Vw = mean driven wheel
    speed x rolling radius [m/s]). No traction control: the driven wheels' slip stays below
    0.07 once the car moves (the slip above 1 in the first 0.1 s is the slip ratio's
    definition at a few mm/s, kappa = (omega Re - Vx) / max(|Vx|, VXLOW/10), not wheel spin)."""

    Options = AccelerationOptions

    def __init__(self, options: AccelerationOptions):
        self.torque, self.ramp = options.torque, options.ramp_time
        self.slope, self.offset = options.power_slope, options.power_offset
        self.rate_hz = options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        self.radius = ctx.vehicle.wheel.rolling_radius
        self.mask = ctx.vehicle.motor.wheel_mask.astype(bool)

    def update(self, t: float, sensors: SensorFrame) -> DriverDemand:
        tq = self.torque * min(t / self.ramp, 1.0)
        w = float(np.mean(sensors.wheel_speed[self.mask]))
        if math.isfinite(self.offset) and w > 0.0:
            p = self.slope * w * self.radius + self.offset
            tq = min(tq, p / w)
        return DriverDemand(torque=tq)


# ---------------------------------------------------------------------------------------------
# Running the plant
# ---------------------------------------------------------------------------------------------
def plant_run(vehicle: str, road, speed_kph: float, duration: float, driver: str, options: dict,
              stiff: bool = False, camber: bool = True, vehicle_set: dict | None = None):
    data = {"name": f"validate_{driver.rsplit(':', 1)[-1]}", "vehicle": vehicle, "road": road,
            "duration": duration, "seed": 1, "initial": {"speed_kph": speed_kph},
            "driver": {"name": driver, "options": options},
            "controller": {"name": "passthrough", "options": {"rate_hz": 1000.0}},
            "sensors": {"preset": "ideal"},
            "plant": {"stiff_suspension": stiff, "tyre_camber": camber},
            "output": {"rrd": False, "parquet": False}}
    if vehicle_set:
        data["vehicle_set"] = vehicle_set
    sc = vehsim.scenario_from_dict(data, None)
    res = vehsim.run(sc)
    if not res.ok:
        raise RuntimeError(f"plant run failed: {res.failure}")
    return sc, res


def run_manoeuvre(name: str, stiff: bool, camber: bool = False):
    m = manoeuvre(name)
    return plant_run(m.vehicle, m.road, m.speed_kph, m.duration, "vehsim.validate.harness:ManoeuvreDriver",
                     {"name": name}, stiff=stiff, camber=camber)


def launch_run(vehicle: str, options: dict, duration: float, wheel_power: float | None = None,
               vehicle_set: dict | None = None):
    """Plant run of a launch from rest on dry asphalt; ``wheel_power`` [W, all driven wheels]
    replaces the vehicle file's motor power, ``vehicle_set`` other vehicle fields. Returns
    (scenario, result)."""
    n = int(load_vehicle(vehicle).motor.wheel_mask.sum())
    vset = dict(vehicle_set or {})
    if wheel_power is not None:
        vset["motor"] = dict(vset.get("motor", {}), max_power=wheel_power / n)
    return plant_run(vehicle, "dry_asphalt", 0.0, duration, "vehsim.validate.harness:AccelerationDriver",
                     dict(options, rate_hz=1000.0), vehicle_set=vset or None)


def vehicle_and_tyre(name: str) -> tuple[VehicleSpec, MagicFormulaTyre]:
    """The vehicle file ``name`` and its own tyre, as a scenario without [tyre] overrides has them."""
    veh = load_vehicle(name)
    return veh, MagicFormulaTyre.from_tir(resolve_tyre(veh.wheel.tyre, None))
