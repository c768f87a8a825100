"""Vehicle data: the frozen :class:`VehicleSpec` read from ``models/vehicles/*.toml``.

One spec describes one vehicle: masses and inertias, geometry, suspension, wheels and tyre,
in-wheel motors, brakes, steering and aerodynamics. The plant (vehsim/model.py) turns it into
the MuJoCo model; the ECU side receives the same spec as the nominal calibration data a real
controller would be tuned with.

Frames: x forward, y left, z up, origin at the vehicle's centre of gravity (total mass,
design ride height). Wheel order is fl, fr, rl, rr everywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehsim.config import field_path, from_mapping, load_toml, merge, param
from vehsim.errors import ConfigError
from vehsim.paths import MODELS_DIR, is_file, relative_to, resolve_tyre

WHEELS = ("fl", "fr", "rl", "rr")
GRAVITY = 9.81  # m/s^2, the value car14.xml uses
WHEEL_DIAMETRAL_SHARE = 0.55  # a wheel's inertia about a diameter / about its spin axis [-]


@dataclass(frozen=True, kw_only=True)
class MassSpec:
    total: float = param(unit="kg", lo=1.0, hi=1e5, doc="total vehicle mass")
    sprung: float = param(unit="kg", lo=1.0, hi=1e5, doc="sprung (body) mass")
    cg_to_front_axle: float = param(unit="m", lo=0.05, hi=10.0)
    cg_to_rear_axle: float = param(unit="m", lo=0.05, hi=10.0)
    cg_height: float = param(unit="m", lo=0.05, hi=3.0, doc="total CG above ground at rest")
    yaw_inertia: float = param(unit="kg m^2", lo=1.0, hi=1e6, doc="total vehicle Iz about the CG")
    roll_inertia: float = param(unit="kg m^2", lo=1.0, hi=1e6, doc="sprung mass Ix about its CG")
    pitch_inertia: float = param(unit="kg m^2", lo=1.0, hi=1e6, doc="sprung mass Iy about its CG")

    def validate(self, source, prefix):
        if self.sprung >= self.total:
            raise ConfigError(source, f"{prefix}.sprung", self.sprung,
                              f"must be below mass.total = {self.total:g} kg")


@dataclass(frozen=True, kw_only=True)
class WheelSpec:
    tyre: str = param(doc="tyre property file: models/tyres/<name>.tir or a path")
    rolling_radius: float = param(unit="m", lo=0.1, hi=1.0, doc="nominal effective radius (ECU data)")
    spin_inertia: float = param(unit="kg m^2", lo=0.01, hi=50.0, doc="wheel + motor rotor about its axis")
    mass: float = param(unit="kg", lo=0.5, hi=500.0, doc="rotating wheel mass")
    width: float = param(0.225, unit="m", lo=0.05, hi=1.0, doc="drawn width")
    mu_test: float = param(1.0, lo=0.05, hi=2.0, lo_open=True,
                           doc="friction of the surface the tyre file was measured on")


@dataclass(frozen=True, kw_only=True)
class AxleSuspensionSpec:
    wheel_rate: float = param(unit="N/m", lo=100.0, hi=1e8, doc="spring rate at the wheel")
    damping: float = param(unit="N s/m", lo=0.0, hi=1e6, doc="damper rate at the wheel")
    bump_travel: float = param(0.08, unit="m", lo=0.005, hi=0.5, doc="travel to the bump stop")
    rebound_travel: float = param(0.08, unit="m", lo=0.005, hi=0.5, doc="travel to the rebound stop")
    anti_roll: float = param(0.0, unit="N/m", lo=0.0, hi=1e8, doc="bar rate per metre of left-right travel")
    unsprung_mass: float = param(unit="kg", lo=1.0, hi=1000.0, doc="per corner, wheel included")


@dataclass(frozen=True, kw_only=True)
class SuspensionSpec:
    front: AxleSuspensionSpec
    rear: AxleSuspensionSpec


@dataclass(frozen=True, kw_only=True)
class TrackSpec:
    front: float = param(unit="m", lo=0.3, hi=5.0)
    rear: float = param(unit="m", lo=0.3, hi=5.0)


@dataclass(frozen=True, kw_only=True)
class MotorSpec:
    """In-wheel motor, identical on every driven wheel; torques at the wheel."""

    driven: tuple[str, ...] = param(("fl", "fr", "rl", "rr"), min_items=1, doc="driven wheels, at least one")
    max_torque: float = param(unit="N m", lo=0.0, hi=1e5, doc="motoring limit in the constant-torque range")
    max_power: float = param(unit="W", lo=1.0, hi=1e7, lo_open=True, doc="motoring limit above base speed")
    regen_torque: float = param(unit="N m", lo=0.0, hi=1e5, doc="regenerative limit")
    regen_power: float = param(unit="W", lo=1.0, hi=1e7, lo_open=True, doc="regenerative limit above base speed")
    gear_ratio: float = param(1.0, lo=0.1, hi=50.0, doc="motor to wheel; 1 for direct in-wheel drive")
    order: int = param(1, lo=1, hi=2, doc="1: first-order lag (seed 000 eq 9), 2: second-order (seed 001 eq 10)")
    time_constant: float = param(0.01, unit="s", lo=1e-4, hi=1.0, doc="first-order lag")
    natural_frequency: float = param(100.0, unit="rad/s", lo=1.0, hi=1e4, doc="second-order lag")
    damping_ratio: float = param(0.8, lo=0.05, hi=5.0, doc="second-order lag")
    regen_fade_speed: float = param(1.5, unit="m/s", lo=0.0, hi=20.0,
                                    doc="regenerative torque fades linearly to 0 below this wheel speed x rolling radius")

    def validate(self, source, prefix):
        for w in self.driven:
            if w not in WHEELS:
                raise ConfigError(source, f"{prefix}.driven", w, f"wheel names are {', '.join(WHEELS)}")
        if len(set(self.driven)) != len(self.driven):
            raise ConfigError(source, f"{prefix}.driven", list(self.driven), "each wheel at most once")

    @property
    def wheel_mask(self) -> np.ndarray:
        return np.array([w in self.driven for w in WHEELS], dtype=float)


@dataclass(frozen=True, kw_only=True)
class BrakeSpec:
    gain_front: float = param(unit="N m/bar", lo=0.0, hi=1e3)
    gain_rear: float = param(unit="N m/bar", lo=0.0, hi=1e3)
    time_constant: float = param(0.05, unit="s", lo=1e-4, hi=2.0, doc="pressure build-up lag")
    max_pressure: float = param(150.0, unit="bar", lo=1.0, hi=500.0)

    @property
    def gains(self) -> np.ndarray:
        return np.array([self.gain_front, self.gain_front, self.gain_rear, self.gain_rear])


@dataclass(frozen=True, kw_only=True)
class SteeringSpec:
    max_angle_deg: float = param(35.0, unit="deg", lo=1.0, hi=80.0, doc="road-wheel angle limit, front")
    max_rate_deg_s: float = param(600.0, unit="deg/s", lo=1.0, hi=1e4, doc="road-wheel rate limit, front")
    ratio: float = param(16.0, lo=1.0, hi=50.0, doc="steering-wheel to road-wheel ratio")
    rear_steer: bool = param(False, doc="four-wheel steering")
    rear_max_angle_deg: float = param(5.0, unit="deg", lo=0.0, hi=30.0)
    rear_max_rate_deg_s: float = param(100.0, unit="deg/s", lo=1.0, hi=1e4)


@dataclass(frozen=True, kw_only=True)
class AeroSpec:
    drag_area: float = param(unit="m^2", lo=0.0, hi=20.0, doc="Cd * A")
    air_density: float = param(1.206, unit="kg/m^3", lo=0.5, hi=2.0)
    centre_height: float = param(0.0, unit="m", lo=-1.0, hi=3.0, doc="drag line above the CG")


@dataclass(frozen=True, kw_only=True)
class BodySpec:
    """What is drawn; it has no effect on the dynamics."""

    length: float = param(4.5, unit="m", lo=0.5, hi=20.0)
    width: float = param(1.8, unit="m", lo=0.5, hi=5.0)
    height: float = param(1.4, unit="m", lo=0.3, hi=5.0)


@dataclass(frozen=True, kw_only=True)
class VehicleSpec:
    name: str
    description: str
    mass: MassSpec
    track: TrackSpec
    wheel: WheelSpec
    suspension: SuspensionSpec
    motor: MotorSpec
    brake: BrakeSpec
    steering: SteeringSpec
    aero: AeroSpec
    body: BodySpec = BodySpec()
    source: str = ""

    def validate(self, source, prefix):
        unsprung = 2 * (self.suspension.front.unsprung_mass + self.suspension.rear.unsprung_mass)
        if abs(self.mass.sprung + unsprung - self.mass.total) > 1e-6 * self.mass.total + 1e-9:
            raise ConfigError(source, "suspension.*.unsprung_mass", unsprung,
                              f"sprung + 4 corners must equal mass.total = {self.mass.total:g} kg "
                              f"(sprung {self.mass.sprung:g} kg)")
        for axle in ("front", "rear"):
            s = getattr(self.suspension, axle)
            if self.wheel.mass >= s.unsprung_mass:
                raise ConfigError(source, f"suspension.{axle}.unsprung_mass", s.unsprung_mass,
                                  f"must exceed wheel.mass = {self.wheel.mass:g} kg (upright carries the rest)")

    # ---- derived geometry --------------------------------------------------------------
    @property
    def wheelbase(self) -> float:
        """Wheelbase L = lf + lr [m]."""
        return self.mass.cg_to_front_axle + self.mass.cg_to_rear_axle

    @property
    def wheel_xy(self) -> np.ndarray:
        """(4, 2) wheel-centre x, y relative to the CG [m], order fl fr rl rr."""
        lf, lr = self.mass.cg_to_front_axle, self.mass.cg_to_rear_axle
        tf, tr = self.track.front / 2, self.track.rear / 2
        return np.array([[lf, tf], [lf, -tf], [-lr, tr], [-lr, -tr]])

    @property
    def unsprung_masses(self) -> np.ndarray:
        """(4,) unsprung mass per corner [kg]."""
        f, r = self.suspension.front.unsprung_mass, self.suspension.rear.unsprung_mass
        return np.array([f, f, r, r])

    @property
    def corner_yaw_inertia(self) -> float:
        """What the four corners (unsprung masses at the wheel centres, and the wheels about a
        diameter) add to the total yaw inertia about the CG [kg m^2]."""
        xy = self.wheel_xy
        return float((self.unsprung_masses * (xy[:, 0] ** 2 + xy[:, 1] ** 2)).sum()
                     + 4 * WHEEL_DIAMETRAL_SHARE * self.wheel.spin_inertia)

    @property
    def sprung_cg_xy(self) -> np.ndarray:
        """(2,) the sprung mass's CG in the plane relative to the total CG [m]: where it must be
        for the corners and the body to balance about the total CG."""
        return -(self.unsprung_masses[:, None] * self.wheel_xy).sum(axis=0) / self.mass.sprung

    @property
    def sprung_yaw_inertia(self) -> float:
        """The body's yaw inertia about its own CG [kg m^2]: the total less the corners' and the
        body's offset from the total CG (parallel axes)."""
        c = self.sprung_cg_xy
        return self.mass.yaw_inertia - self.corner_yaw_inertia - self.mass.sprung * float(c @ c)

    @property
    def static_wheel_loads(self) -> np.ndarray:
        """(4,) static vertical tyre loads on flat ground [N] (seed 000 eq 5 at ax = ay = 0)."""
        m, lf, lr = self.mass.total, self.mass.cg_to_front_axle, self.mass.cg_to_rear_axle
        front = m * GRAVITY * lr / (2 * self.wheelbase)
        rear = m * GRAVITY * lf / (2 * self.wheelbase)
        return np.array([front, front, rear, rear])

    @property
    def steered(self) -> tuple[str, ...]:
        return WHEELS if self.steering.rear_steer else ("fl", "fr")


def vehicles_dir() -> Path:
    return MODELS_DIR / "vehicles"


def list_vehicles() -> list[str]:
    return sorted(p.stem for p in vehicles_dir().glob("*.toml"))


def vehicle_tyre_path(vehicle: VehicleSpec, named_by=None) -> Path:
    """The tyre file ``vehicle.wheel.tyre`` names: a bundled tyre, or a .tir path relative to
    the vehicle file (``vehicle.source``; else to ``named_by``, the file that gave an inline
    vehicle). A missing one is a ConfigError naming that file and ``wheel.tyre``."""
    owner = vehicle.source or named_by
    return resolve_tyre(relative_to(vehicle.wheel.tyre, owner), owner, "wheel.tyre")


def load_vehicle(name_or_path: str | Path, overrides: dict | None = None,
                 referrer: str | Path | None = None, overrides_field: str = "vehicle_set") -> VehicleSpec:
    """Load ``models/vehicles/<name>.toml`` (or a path), with optional nested overrides.

    ``referrer`` is the file that names the vehicle (a scenario), for error messages; an
    error the ``overrides`` cause is reported against it, as ``<overrides_field>.<field>``
    (the vehicle file alone is checked first: its own errors name it).
    """
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = vehicles_dir() / f"{name_or_path}.toml"
        if not is_file(path):
            raise ConfigError(referrer, "vehicle", str(name_or_path),
                              f"unknown vehicle; known: {', '.join(list_vehicles())}")
    elif not is_file(path):
        raise ConfigError(referrer, "vehicle", str(name_or_path), "vehicle file not found")
    data = {"source": str(path), **load_toml(path)}
    spec = from_mapping(VehicleSpec, data, path)
    if not overrides:
        return spec
    try:
        return from_mapping(VehicleSpec, merge(data, overrides), path)
    except ConfigError as exc:
        raise ConfigError(referrer, field_path(overrides_field, exc.field), exc.value,
                          f"{exc.allowed} (vehicle {path.name} with {overrides_field})") from None


def steer_limits(spec: SteeringSpec) -> tuple[np.ndarray, np.ndarray]:
    """(4,) road-wheel angle limits [rad] and rate limits [rad/s]; rear zero without 4WS."""
    ang = math.radians(spec.max_angle_deg)
    rate = math.radians(spec.max_rate_deg_s)
    rear_ang = math.radians(spec.rear_max_angle_deg) if spec.rear_steer else 0.0
    rear_rate = math.radians(spec.rear_max_rate_deg_s)
    return np.array([ang, ang, rear_ang, rear_ang]), np.array([rate, rate, rear_rate, rear_rate])
