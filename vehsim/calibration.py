"""The ECU's calibration data, built from its own vehicle and tyre files (plant side).

A scenario's ``[ecu]`` table says what the ECU was calibrated with::

    [ecu]
    vehicle = "seed000_ev"     # default: the scenario's vehicle file, as shipped
    tyre = "ev_225_55R17"      # default: the tyre the ECU's vehicle file names
    mass_scale = 1.15          # the ECU believes the car 15 % heavier (payload on the body)
    road_mu = 0.5              # the ECU is told the road friction (an oracle; default: not told)
    oracle_faults = true       # the ECU is told the scenario's motor fault schedule (an oracle)
    [ecu.vehicle_set]          # the ECU's own overrides of its vehicle file
    mass.cg_height = 0.6
    [ecu.link]                 # the command path ECU -> actuators: latency, jitter, loss (vehsim.link_model)
    latency_ms = 5.0

The scenario's ``vehicle_set`` changes the truth only, never the ECU: "the ECU believes
m = 1412 kg while the car carries 1600 kg" is ``vehicle_set.mass.total = 1600`` (with
``mass.sprung``) and nothing else. The tyre's data-sheet figures (effective rolling radius,
cornering and slip stiffness at the static loads) are derived here, from the ECU's own
``.tir`` file and vehicle data, as a supplier's data sheet would give them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vehsim.config import param
from vehsim.ecu_api import Calibration, TyreData
from vehsim.errors import ConfigError
from vehsim.linear import pneumatic_trail
from vehsim.link_model import LinkSpec
from vehsim.paths import resolve_tyre
from vehsim.tyre.magic_formula import (INDEX, MagicFormulaTyre, cornering_stiffness,
                                       effective_rolling_radius, longitudinal_slip_stiffness)
from vehsim.vehicle import VehicleSpec, load_vehicle, vehicle_tyre_path


@dataclass(frozen=True, kw_only=True)
class EcuTable:
    """``[ecu]``: the ECU's own calibration files (see the module docstring)."""

    vehicle: str | None = param(None, doc="vehicle name or .toml path; default the scenario's")
    vehicle_set: dict = field(default_factory=dict)
    tyre: str | None = param(None, doc="tyre name or .tir path; default the ECU vehicle's tyre")
    mass_scale: float = param(1.0, lo=0.5, hi=2.0,
                              doc="ECU mass = mass_scale x its vehicle file's; the difference is "
                                  "payload on the body (sprung mass and body inertias scale with it)")
    road_mu: float | None = param(None, lo=0.05, hi=1.5,
                                  doc="the road friction the ECU is told (an oracle, for studies that separate "
                                      "friction estimation from control); plug-ins with an unbound mu input use it")
    link: LinkSpec = LinkSpec()      # [ecu.link]: the command path's delay and loss (vehsim.link_model)
    oracle_faults: bool = param(False, doc="the ECU is told the scenario's [[faults]] schedule (an oracle, for "
                                           "studies that separate fault estimation from fault-tolerant control)")


def scaled_mass(vehicle: VehicleSpec, scale: float) -> VehicleSpec:
    """``vehicle`` with its total mass times ``scale`` (above or below 1): the difference is
    payload on the body, distributed like the body's own mass, so the body's inertias (roll,
    pitch and its own yaw inertia) scale with the sprung mass; the unsprung masses and the
    total CG are unchanged. The total yaw inertia follows: the corners' part, the body's own
    part scaled, and the body's (moved) offset from the total CG. Scaling the body alike keeps
    it a physical rigid body (its inertias' triangle inequality holds as for the nominal car)."""
    if scale == 1.0:
        return vehicle
    m = vehicle.mass
    sprung = m.sprung + (scale - 1.0) * m.total
    if sprung <= 0.0:
        raise ValueError(f"mass_scale {scale:g} removes more than the body's mass")
    ratio = sprung / m.sprung
    loaded = dataclasses.replace(vehicle, mass=dataclasses.replace(m, total=scale * m.total, sprung=sprung))
    c = loaded.sprung_cg_xy
    yaw = vehicle.corner_yaw_inertia + sprung * float(c @ c) + ratio * vehicle.sprung_yaw_inertia
    mass = dataclasses.replace(loaded.mass, yaw_inertia=yaw, roll_inertia=m.roll_inertia * ratio,
                               pitch_inertia=m.pitch_inertia * ratio)
    return dataclasses.replace(vehicle, mass=mass)


class FrozenParams(dict):
    """A dict that refuses changes (and still pickles, unlike MappingProxyType: scenarios go
    to sweep worker processes)."""

    def _refuse(self, *args, **kwargs):
        raise TypeError("the ECU's tyre parameters are read-only")

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = _refuse  # type: ignore[assignment]

    def __reduce__(self):
        return FrozenParams, (dict(self),)


def _frozen(values) -> np.ndarray:
    """A read-only float array: calibration data every plug-in shares must not change."""
    a = np.array(values, dtype=float)
    a.flags.writeable = False
    return a


def tyre_data(tyre: MagicFormulaTyre, vehicle: VehicleSpec) -> TyreData:
    """The ECU's :class:`TyreData` of ``tyre`` on ``vehicle`` (figures at its static loads);
    its arrays are read-only and its parameters a read-only mapping."""
    loads = vehicle.static_wheel_loads
    spin = tyre.longvl / tyre.unloaded_radius  # free rolling at the file's reference speed
    radius = [effective_rolling_radius(tyre.p, fz, spin, 0.0) for fz in loads]
    params = FrozenParams({key: float(tyre.p[i]) for key, i in INDEX.items()})
    return TyreData(name=tyre.name, source=str(tyre.source), params=params, side=tyre.side,
                    unloaded_radius=tyre.unloaded_radius, rolling_radius=_frozen(radius),
                    cornering_stiffness=_frozen(cornering_stiffness(tyre, loads)),
                    slip_stiffness=_frozen(longitudinal_slip_stiffness(tyre, loads)),
                    pneumatic_trail=_frozen(pneumatic_trail(tyre, loads)))


def calibration_of(vehicle: VehicleSpec, tyre: MagicFormulaTyre, sources: dict | None = None,
                   road_mu: float | None = None) -> Calibration:
    """Calibration data of ``vehicle`` on ``tyre`` as given (a driver gets the scenario's)."""
    return Calibration(vehicle=vehicle, tyre=tyre_data(tyre, vehicle),
                       sources=sources or {"vehicle": vehicle.source, "tyre": str(tyre.source)},
                       road_mu=road_mu)


def load_calibration(table: EcuTable, scenario_vehicle: str, source, *, relative=lambda p: p) -> Calibration:
    """The ECU's calibration for a scenario: ``table`` (its ``[ecu]``), the scenario's
    ``vehicle`` entry (the default ECU vehicle file) and the scenario file ``source`` (for
    error messages; ``relative`` resolves paths relative to it)."""
    name = table.vehicle or scenario_vehicle
    try:
        vehicle = load_vehicle(relative(name), table.vehicle_set, source, "ecu.vehicle_set")
    except ConfigError as exc:
        if exc.field == "vehicle":      # the name itself: ecu.vehicle or the scenario's vehicle
            raise ConfigError(source, "ecu.vehicle", name, exc.allowed) from None
        raise
    vehicle = scaled_mass(vehicle, table.mass_scale)
    path = resolve_tyre(relative(table.tyre), source, "ecu.tyre") if table.tyre else vehicle_tyre_path(vehicle, source)
    tyre = MagicFormulaTyre.from_tir(path)
    sources = {"vehicle": str(vehicle.source), "tyre": str(Path(path))}
    if table.vehicle_set:
        sources["vehicle_set"] = repr(table.vehicle_set)
    if table.mass_scale != 1.0:
        sources["mass_scale"] = f"{table.mass_scale:g}"
    if table.road_mu is not None:
        sources["road_mu"] = f"{table.road_mu:g}"
    return calibration_of(vehicle, tyre, sources, table.road_mu)
