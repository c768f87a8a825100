"""Scenarios: vehicle + tyre + road + initial state + plug-ins + duration + seed, from TOML.

Everything is validated on load, plug-ins included, so a bad scenario fails before anything
runs, with a message naming the file and the field. Example (``scenarios/step_steer.toml``)::

    name = "step_steer"
    vehicle = "seed000_ev"         # models/vehicles/<name>.toml, or a path
    road = "dry_asphalt"           # models/roads/<name>.toml, a path, or an inline table
    duration = 6.0                 # s
    seed = 1
    [initial]
    speed_kph = 80.0
    [driver]
    name = "open_loop"
    [driver.options]
    speed_kph = 80.0
    steer = { kind = "step", amplitude = 30.0, start = 1.0, rise_time = 0.15 }  # deg SWA

Overrides use dotted paths (``initial.speed_kph=100``, ``vehicle_set.mass.total=1500``);
a few have short names: ``duration``, ``seed``, ``vehicle``, ``road``, and ``speed_kph``
(the initial speed, and the driver's hold speed where the scenario's driver holds one).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vehsim.actuators import FaultEvent
from vehsim.calibration import EcuTable, calibration_of, load_calibration, scaled_mass
from vehsim.config import check_depth, field_path, from_mapping, load_toml, param, set_path
from vehsim.ecu_api import Calibration, Track
from vehsim.ecu_config import (StackSpec, StageSpec, expand_stack, resolve_stack, validate_plugin,
                               stage_tables, validate_options)
from vehsim.errors import ConfigError
from vehsim.manoeuvres import iso3888
from vehsim.manoeuvres.iso3888 import Footprint, max_path_margin
from vehsim.manoeuvres.iso4138 import circle_path
from vehsim.manoeuvres.loop import ISO3888_1_LENGTH, dlc_loop_path, lap_length
from vehsim.metrics import PhasePlaneBand
from vehsim.paths import relative_to, resolve_tyre  # resolve_tyre: callers import it from here
from vehsim.plant.initial import InitialState
from vehsim.plant.step_limit import check_step
from vehsim.plugins import create
from vehsim.road import Road, bundled_roads, load_road
from vehsim.sensors import SensorSuiteSpec, load_sensor_spec
from vehsim.tyre.magic_formula import MagicFormulaTyre
from vehsim.tyre.models import TyreChoice, TyreModel, resolve_tyre_model
from vehsim.vehicle import WHEELS, VehicleSpec, load_vehicle, vehicle_tyre_path

ALIASES = {"speed_kph": "initial.speed_kph"}

MAX_PATH_POINTS = 2_000_000   # of a [track]'s reference path (16 B each)

#: A scenario's name: it names its output directory (runs/<name>), so a plain file name.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")


@dataclass(frozen=True, kw_only=True)
class InitialSpec:
    speed_kph: float = param(0.0, unit="km/h", lo=0.0, hi=400.0)
    x: float = param(0.0, unit="m")
    y: float = param(0.0, unit="m")
    yaw_deg: float = param(0.0, unit="deg", lo=-360.0, hi=360.0)

    def state(self) -> InitialState:
        return InitialState(x=self.x, y=self.y, yaw=math.radians(self.yaw_deg), speed=self.speed_kph / 3.6)


@dataclass(frozen=True, kw_only=True)
class PluginSpec:
    name: str = param("none")
    options: dict = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class FaultSpec:
    time: float = param(unit="s", lo=0.0)
    wheel: str = param(choices=WHEELS)
    eta: float = param(lo=0.0, hi=1.0, doc="fault factor: 1 healthy, 0 total loss")


@dataclass(frozen=True, kw_only=True)
class PlantSpec:
    dt: float = param(0.001, unit="s", lo=1e-4, hi=0.005)
    stiff_suspension: bool = param(False, doc="x1000 wheel rates: a rigid-body car")
    tyre_use_mode: int = param(111, lo=111, hi=222, doc="MFeval useMode of the plant's tyres")
    tyre_camber: bool = param(True, doc="false: tyres see zero inclination (as planar reference models)")


@dataclass(frozen=True, kw_only=True)
class OutputSpec:
    parquet: bool = param(True)
    rrd: bool = param(True)
    rrd_rate_hz: float = param(200.0, unit="Hz", lo=1.0, hi=10000.0, doc="sample rate of run.rrd")
    review: str = param("auto", choices=("auto", "handling", "braking", "traction", "estimation", "controllers"),
                        doc="the page run.rrd opens on (auto: from the manoeuvre, the course and the ECU stack)")


@dataclass(frozen=True, kw_only=True)
class TrackTable:
    """``[track]``: a cone course built from the vehicle's body width (``vehicle.body.width``).

    ``kind``: none, iso3888_1 (double lane change), iso3888_2 (obstacle avoidance); the entry
    of section 1 at world (x0, y0), approach along +x (``vehsim.manoeuvres.iso3888``). The
    reference path (the layout's centre line) runs from ``lead_in`` m before the entry to
    ``run_out`` m after the exit, every ``ds`` m. ``circle``: ISO 4138 constant radius;
    ``dlc_loop``: a closed stadium with an ISO 3888-1 double lane change on each straight
    and half turns of ``radius``, for ``laps`` laps (soak runs; :mod:`vehsim.manoeuvres.loop`;
    no cones are evaluated).
    """

    kind: str = param("none", choices=("none", "iso3888_1", "iso3888_2", "circle", "dlc_loop"))
    x0: float = param(0.0, unit="m")
    y0: float = param(0.0, unit="m")
    to_left: bool = param(True, doc="lane change to the left (false mirrors the course)")
    lane_offset: float | None = param(None, unit="m", lo=0.0, hi=20.0,
                                      doc="standard's value (3.5 m for 3888-1, 1 m for 3888-2)")
    lead_in: float = param(100.0, unit="m", lo=0.0, hi=10000.0)
    run_out: float = param(100.0, unit="m", lo=0.0, hi=10000.0)
    ds: float = param(0.25, unit="m", lo=0.01, hi=10.0)
    radius: float = param(100.0, unit="m", lo=5.0, hi=10000.0,
                          doc="circle: radius of the circular path (ISO 4138 constant radius); "
                              "dlc_loop: of the loop's half turns")
    laps: int = param(3, lo=1, hi=1000, doc="circle, dlc_loop: laps of the path")
    path: str = param("centre", choices=("centre", "shaped"),
                      doc="reference path: the gate centres joined by half-cosines, or the "
                          "minimum-curvature path that keeps the body inside the gates")
    path_margin: float = param(0.05, unit="m", lo=0.0, hi=1.0,
                               doc="shaped path: clearance of the body to the lane boundaries "
                                   "(at most half of the narrowest gate's width minus the "
                                   "body width, checked at load)")
    path_smoothing: float = param(2.0, unit="m", lo=0.0, hi=50.0,
                                  doc="shaped path: weight length of the curvature-rate term")

    def validate(self, source, prefix):
        length = self.lead_in + (self.laps * 2 * math.pi * self.radius if self.kind == "circle" else self.run_out)
        if self.kind == "dlc_loop":
            length = self.laps * lap_length(self.lead_in + ISO3888_1_LENGTH + self.run_out, self.radius)
        if length / self.ds > MAX_PATH_POINTS:
            raise ConfigError(source, field_path(prefix, "ds"), self.ds,
                              f"at least {length / MAX_PATH_POINTS:.3g} m for this course: the reference "
                              f"path ({length:.6g} m) has at most {MAX_PATH_POINTS} points")

    def circle_path(self):
        """kind = circle: from ``lead_in`` m before (x0, y0) straight along +x, then ``laps``
        counterclockwise laps of ``radius`` centred ``radius`` to the left of (x0, y0)."""
        return circle_path(self.radius, x0=self.x0, y0=self.y0, lead_in=self.lead_in,
                           laps=self.laps, ds=self.ds)

    def reference_path(self, layout, vehicle: VehicleSpec):
        """The (N, 2) world path a path-following driver is given for ``layout``."""
        if self.path == "centre":
            return layout.reference_path(self.ds, self.lead_in, self.run_out)
        foot = Footprint.of_body(vehicle.body.length, vehicle.body.width)
        return layout.shaped_path(foot, margin=self.path_margin, ds=max(self.ds, 0.5),
                                  lead_in=self.lead_in, run_out=self.run_out,
                                  smoothing=self.path_smoothing)

    def check_path_margin(self, vehicle: VehicleSpec, source) -> None:
        """ConfigError when the shaped path cannot keep the body ``path_margin`` inside every
        gate (body width + 2 x margin wider than the narrowest gate)."""
        if self.path != "shaped":
            return
        lay = self.layout(vehicle)
        if lay is None:
            return
        most = max_path_margin(lay, vehicle.body.width)
        if self.path_margin > most + 1e-9:
            gate = min(lay.gates, key=lambda g: g.width)
            raise ConfigError(source, "track.path_margin", self.path_margin,
                              f"allowed [0, {math.floor(most * 1000) / 1000:g}] m for this "
                              f"course and vehicle: the narrowest gate (section {gate.section}, "
                              f"{gate.width:.3f} m) must hold the body width "
                              f"{vehicle.body.width:g} m + 2 x path_margin")

    def layout(self, vehicle: VehicleSpec):
        """The TrackLayout (None for kind = none)."""
        if self.kind in ("none", "circle", "dlc_loop"):      # no cones to evaluate
            return None
        build = iso3888.iso3888_1 if self.kind == "iso3888_1" else iso3888.iso3888_2
        kw = {} if self.lane_offset is None else {"lane_offset": self.lane_offset}
        return build(vehicle.body.width, x0=self.x0, y0=self.y0, to_left=self.to_left, **kw)


@dataclass(frozen=True, kw_only=True)
class ManoeuvreTable:
    """``[manoeuvre]``: which standard's metrics to add to metrics.json (see vehsim.api).

    kind: none; step_steer (ISO 7401, ``steady_window``); sine_with_dwell (FMVSS 126,
    ``a_deg`` = the quantity A in deg of steering wheel, required; the commanded amplitude is
    the peak of driver.steering_wheel_angle); lane_change (cone hits, path deviation, pass/fail
    from ``[track]`` when there is one); braking (stopping distance, lateral deviation and
    heading change from ``t_brake``, default the first instant the driver brakes or
    demands negative torque; with the wheel-slip metrics of a launch); launch (time and
    distance from ``t_start``, default the first positive torque demand, to ``v_target``;
    peak slip from ``t_start`` + ``slip_settle``, traction efficiency, lateral deviation and
    heading change at the end); steady_state_circular (ISO 4138 understeer gradient fitted
    over ``ay_min`` <= |ay| <= ``ay_max`` from ``t_settle``; ay_min < ay_max, and the
    samples must span at least half of that range, else ``manoeuvre.error`` says why).
    """

    kind: str = param("none", choices=("none", "step_steer", "sine_with_dwell", "lane_change",
                                       "braking", "launch", "steady_state_circular"))
    steady_window: float = param(1.0, unit="s", lo=0.01, hi=100.0, doc="step_steer")
    a_deg: float | None = param(None, unit="deg", lo=0.0, lo_open=True, hi=360.0,
                                doc="sine_with_dwell: A, steering-wheel angle at 0.3 g")
    gvwr: float | None = param(None, unit="kg", lo=1.0, hi=1e5,
                               doc="sine_with_dwell: GVWR for the 1.83 / 1.52 m limit "
                                   "(default: the vehicle's mass)")
    t_brake: float | None = param(None, unit="s", lo=0.0, doc="braking: start of braking")
    v_stop: float = param(0.1, unit="m/s", lo=0.0, lo_open=True, hi=10.0, doc="braking: stop speed")
    t_start: float | None = param(None, unit="s", lo=0.0, doc="launch: start of the launch")
    v_target: float = param(50.0 / 3.6, unit="m/s", lo=0.1, hi=100.0,
                            doc="launch: the speed timed (default 50 km/h)")
    slip_settle: float = param(0.3, unit="s", lo=0.0, hi=100.0,
                               doc="braking, launch: peak slip counted from this long after the start")
    slip_speed_floor: float = param(2.0, unit="m/s", lo=0.0, hi=50.0,
                                    doc="braking: peak slip counted while the car is faster (ABS "
                                        "hands over at walking pace, where the ISO slip is ill-conditioned)")
    ay_max: float = param(4.0, unit="m/s^2", lo=0.1, hi=20.0,
                          doc="steady_state_circular: upper end of the linear range fitted")
    ay_min: float = param(0.5, unit="m/s^2", lo=0.0, hi=20.0,
                          doc="steady_state_circular: lower end of the fitted range")
    t_settle: float = param(3.0, unit="s", lo=0.0, doc="steady_state_circular: samples from this time")

    def validate(self, source, prefix):
        if self.kind == "sine_with_dwell" and self.a_deg is None:
            raise ConfigError(source, f"{prefix}.a_deg", None,
                              "sine_with_dwell needs a_deg, the steering-wheel angle A [deg] at 0.3 g")
        if not self.ay_min < self.ay_max:
            raise ConfigError(source, f"{prefix}.ay_min", self.ay_min,
                              f"must be below ay_max = {self.ay_max} m/s^2 (the fitted range "
                              f"ay_min <= |ay| <= ay_max)")


@dataclass(frozen=True, kw_only=True)
class StabilityBandTable:
    """``[stability_band]``: seed 000 eq 32's beta-betadot stable region, B1 <= A beta + beta_dot
    <= B2, with constant parameters (the seed makes them functions of vx, delta_f and mu and
    gives no numbers, so a scenario states its own). With it, metrics.json gets the
    phase-plane excursion (time outside, largest excess) and run.rrd draws the boundary."""

    slope: float | None = param(None, unit="1/s", lo=0.0, hi=1e3, doc="A")
    lower: float | None = param(None, unit="rad/s", lo=-100.0, hi=100.0, doc="B1")
    upper: float | None = param(None, unit="rad/s", lo=-100.0, hi=100.0, doc="B2")

    def validate(self, source, prefix):
        given = {k: getattr(self, k) for k in ("slope", "lower", "upper")}
        if any(v is not None for v in given.values()) and any(v is None for v in given.values()):
            missing = ", ".join(k for k, v in given.items() if v is None)
            raise ConfigError(source, f"{prefix}.{missing.split(', ')[0]}", None,
                              f"a stability band needs slope, lower and upper together (missing: {missing})")
        if self.slope is not None and not self.lower < self.upper:
            raise ConfigError(source, f"{prefix}.lower", self.lower,
                              f"lower (B1) must be below upper (B2) = {self.upper} rad/s")


@dataclass(frozen=True, kw_only=True)
class ScenarioFile:
    """The TOML schema of a scenario (validated); :func:`load_scenario` resolves it."""

    name: str
    description: str = ""
    vehicle: str
    vehicle_set: dict = field(default_factory=dict)
    mass_scale: float = param(1.0, lo=0.5, hi=2.0,
                              doc="the car's mass = mass_scale x its vehicle file's (after vehicle_set): "
                                  "payload on the body (or taken off it, below 1), the body's inertias "
                                  "scaled with its mass (the car, never the ECU: that is ecu.mass_scale)")
    tyre: TyreChoice = TyreChoice()
    road: Any = "dry_asphalt"
    duration: float = param(unit="s", lo=0.001, hi=36000.0)
    seed: int = param(0, lo=0, hi=2**32 - 1)
    initial: InitialSpec = InitialSpec()
    driver: PluginSpec = PluginSpec(name="open_loop")
    ecu: EcuTable = EcuTable()
    estimators: tuple[StageSpec, ...] = ()
    controllers: tuple[StageSpec, ...] = ()
    estimator: StageSpec | None = None     # older scenarios: one estimator
    controller: StageSpec | None = None    # older scenarios: one controller (default passthrough)
    sensors: dict = field(default_factory=dict)
    faults: tuple[FaultSpec, ...] = ()
    plant: PlantSpec = PlantSpec()
    output: OutputSpec = OutputSpec()
    track: TrackTable = TrackTable()
    manoeuvre: ManoeuvreTable = ManoeuvreTable()
    stability_band: StabilityBandTable = StabilityBandTable()

    def validate(self, source, prefix):
        if not NAME_PATTERN.fullmatch(self.name):
            raise ConfigError(source, field_path(prefix, "name"), self.name,
                              "a file name (it names the output directory runs/<name>): 1 to 100 "
                              "letters, digits, '_', '-' and '.', starting with a letter or digit")


@dataclass(frozen=True)
class Scenario:
    """A resolved, validated scenario, ready to run."""

    file: ScenarioFile
    source: str
    vehicle: VehicleSpec
    tyre: MagicFormulaTyre
    tyre_model: TyreModel
    road: Road
    sensors: SensorSuiteSpec
    faults: tuple[FaultEvent, ...]
    raw: dict
    stack: StackSpec
    calibration: Calibration           # what the ECU was calibrated with ([ecu])
    driver_calibration: Calibration    # the test driver's: the scenario's own vehicle and tyre

    @property
    def name(self) -> str:
        return self.file.name

    def stability_band(self):
        """The scenario's ``[stability_band]`` as a :class:`vehsim.metrics.PhasePlaneBand`, or None."""
        b = self.file.stability_band
        return None if b.slope is None else PhasePlaneBand(b.slope, b.lower, b.upper)

    def track_layout(self):
        """The scenario's cone course (a ``vehsim.manoeuvres.iso3888.TrackLayout``) or None."""
        return self.file.track.layout(self.vehicle)

    def track(self) -> Track:
        """What a plant-side driver is given of the course (empty without a ``[track]``).

        Built once per Scenario (the shaped path is a QP of ~0.2 s) and cached on the
        instance; every call returns fresh copies of the arrays, so a caller that changes
        them changes nothing else. The cache is not a field (no part of eq, repr or
        ``dataclasses.replace``, which builds a new Scenario that computes its own); a pickled
        Scenario (multiprocessing) carries it along, the same arrays."""
        cached = self.__dict__.get("_track_cache")
        if cached is None:
            cached = self._build_track()
            object.__setattr__(self, "_track_cache", cached)   # frozen: no field, no eq/hash
        return Track(path=None if cached.path is None else cached.path.copy(),
                     cones=None if cached.cones is None else cached.cones.copy())

    def _build_track(self) -> Track:
        if self.file.track.kind == "circle":
            return Track(path=self.file.track.circle_path())
        if self.file.track.kind == "dlc_loop":
            tr = self.file.track
            dlc = iso3888.iso3888_1(self.vehicle.body.width, x0=tr.x0 + tr.lead_in, y0=tr.y0,
                                    **({} if tr.lane_offset is None else {"lane_offset": tr.lane_offset}))
            return Track(path=dlc_loop_path(dlc.reference_path(tr.ds, tr.lead_in, tr.run_out),
                                            tr.radius, tr.laps, tr.ds))
        lay = self.track_layout()
        if lay is None:
            return Track()
        return Track(path=self.file.track.reference_path(lay, self.vehicle), cones=lay.cones.copy())

    def driver(self):
        """A fresh instance of the scenario's driver (the ECU stack is ``stack``, built by
        ``vehsim.ecu_loop``)."""
        spec: PluginSpec = self.file.driver
        return create("driver", spec.name, spec.options, self.source, "driver.options")


def _apply_overrides(data: dict, overrides: dict[str, Any], source) -> dict:
    data = copy.deepcopy(data)
    for key, value in overrides.items():
        dotted = ALIASES.get(key, key.replace("__", "."))
        set_path(data, dotted, value, source)
        # A driver that holds the test speed holds the new one too.
        if key == "speed_kph" and data.get("driver", {}).get("options", {}).get("speed_kph") is not None:
            set_path(data, "driver.options.speed_kph", value, source)
    return data


def scenario_from_dict(data: dict, source: str | Path | None = None, **overrides: Any) -> Scenario:
    """Validate and resolve a scenario table (as read from TOML)."""
    check_depth(data, source)
    for key, value in overrides.items():
        check_depth(value, source, key)
    # A stack file is expanded before the other overrides, so that they can reach into it.
    first = {k: v for k, v in overrides.items() if k == "stack"}
    data = expand_stack(_apply_overrides(data, first, source), source)
    stack_file = data.pop("_stack_file", None)
    data = _apply_overrides(data, {k: v for k, v in overrides.items() if k != "stack"}, source)
    if isinstance(data.get("tyre"), str):  # shorthand: tyre = "file.tir"
        data["tyre"] = {"file": data["tyre"]}
    f = from_mapping(ScenarioFile, data, source)
    if "driver" in data and "name" not in data["driver"]:
        raise ConfigError(source, "driver.name", None, "required field is missing")
    vehicle = scaled_mass(load_vehicle(relative_to(f.vehicle, source), f.vehicle_set, source, "vehicle_set"),
                          f.mass_scale)
    if f.tyre.file:          # the scenario's own tyre: relative to the scenario
        tyre_path = resolve_tyre(relative_to(f.tyre.file, source), source)
    else:                    # the vehicle's: relative to the vehicle file, errors name it
        tyre_path = vehicle_tyre_path(vehicle, source)
    tyre = MagicFormulaTyre.from_tir(tyre_path)
    tyre_model = resolve_tyre_model(f.tyre, source, tyre)
    check_step(f.plant.dt, vehicle, tyre, source)
    if isinstance(f.road, str):
        if not f.road.endswith(".toml") and f.road not in bundled_roads():
            raise ConfigError(source, "road", f.road, f"unknown road; bundled: {', '.join(bundled_roads())}")
        road = load_road(relative_to(f.road, source) if f.road.endswith(".toml") else f.road, source)
    elif isinstance(f.road, dict):
        road = Road.from_config(f.road, source, field_prefix="road")
    else:
        raise ConfigError(source, "road", f.road, "a road name, a .toml path, or an inline table")
    sensors = load_sensor_spec(f.sensors, source)
    faults = tuple(FaultEvent(time=x.time, wheel=WHEELS.index(x.wheel), eta=x.eta) for x in f.faults)
    if f.plant.tyre_use_mode not in (111, 121, 211, 221):
        raise ConfigError(source, "plant.tyre_use_mode", f.plant.tyre_use_mode,
                          "one of 111, 121, 211, 221 (turn slip is not modelled)")
    f.track.check_path_margin(vehicle, source)
    if f.driver.name == "path_follow":
        if f.track.kind == "none":
            raise ConfigError(source, "track.kind", "none",
                              "the path_follow driver needs a course: iso3888_1, iso3888_2 or circle")
        if not sensors.gnss.enabled:
            raise ConfigError(source, "sensors.gnss.enabled", False,
                              "the path_follow driver reads its position from GNSS: set true")
    if f.driver.name == "none":
        raise ConfigError(source, "driver.name", "none", "a scenario needs a driver")
    stage_source = stack_file or source      # a stack file's stages are reported against it
    stack = resolve_stack(*stage_tables(f.estimators, f.controllers, f.estimator, f.controller, source),
                          stage_source, stack_file)
    calibration = load_calibration(f.ecu, f.vehicle, source, relative=lambda p: relative_to(p, source))
    if f.ecu.oracle_faults:
        calibration = dataclasses.replace(calibration, motor_faults=tuple((x.time, x.wheel, x.eta) for x in faults),
                                          sources=dict(calibration.sources) | {"motor_faults": "oracle"})
    scenario = Scenario(f, str(source or "<inline>"), vehicle, tyre, tyre_model, road, sensors, faults,
                        data, stack, calibration, calibration_of(vehicle, tyre))
    # unknown plug-ins, bad options or rates fail here, before anything runs
    validate_plugin("driver", f.driver.name, f.driver.options, source, "driver", f.plant.dt)
    validate_options(stack, stage_source, f.plant.dt)
    return scenario


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None, **kw: Any) -> Scenario:
    """Load ``path`` with ``overrides`` (dotted keys) and keyword overrides (``speed_kph=80``).
    ``path``: a scenario file, or the name of a bundled one (``"step_steer"``), as ``vehsim run``."""
    from vehsim.paths import resolve_scenario
    path = resolve_scenario(str(path))
    data = load_toml(path)
    return scenario_from_dict(data, path, **(overrides or {}), **kw)

