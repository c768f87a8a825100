"""The plug-in registry: find a driver, estimator or controller layer by name, build it from
its options, and describe it (``vehsim list``, ``vehsim info --plugin``).

Plug-in names are defined once, as entry points in ``pyproject.toml`` (groups
``vehsim.drivers``, ``vehsim.estimators``, ``vehsim.controllers``); a third-party package
registers its own the same way. A scenario may also name a class by import path,
``package.module:Class``. The contract plug-ins are written against is
:mod:`vehsim.ecu_api`.

A plug-in class with an ``Options`` dataclass is built as ``Class(options)`` from the
validated table (unknown keys, wrong types and out-of-range values are a ConfigError naming
the file and field); one with a ``from_options(table, source, where)`` classmethod builds
itself (a replay driver reading its trace file); any other is called as ``Class(**table)``.
"""

from __future__ import annotations

import dataclasses
import importlib
import typing
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, Mapping

from vehsim.config import from_mapping
from vehsim.errors import ConfigError

# Re-exported for plug-ins written before vehsim.ecu_api existed.
from vehsim.ecu_api import (ActuatorCommand, DriverDemand, GnssFix, PluginContext,  # noqa: F401
                            SensorFrame, Track)

GROUPS = {"driver": "vehsim.drivers", "estimator": "vehsim.estimators", "controller": "vehsim.controllers"}


def available(kind: str) -> dict[str, Any]:
    """Registered plug-ins of ``kind`` ('driver' | 'estimator' | 'controller'): name -> entry point."""
    return {ep.name: ep for ep in entry_points(group=GROUPS[kind])}


def _import(target: str, source, where: str):
    """'package.module:Class' -> the class, for plug-ins not registered as entry points."""
    module, _, attr = target.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(source, where, target, f"cannot import plug-in: {exc}") from None


def plugin_class(kind: str, name: str, source=None, where: str = "") -> type:
    """The class of plug-in ``name`` of ``kind`` (a ConfigError naming the field if unknown)."""
    found = available(kind)
    if name in found:
        try:
            return found[name].load()
        except (ImportError, AttributeError) as exc:
            raise ConfigError(source, where or f"{kind}.name", name,
                              f"registered {kind} cannot be loaded: {exc}") from None
    if ":" in name:
        return _import(name, source, where or f"{kind}.name")
    raise ConfigError(source, where or f"{kind}.name", name,
                      f"unknown {kind}; available: {', '.join(sorted(found)) or 'none'}")


def create(kind: str, name: str, options: Mapping[str, Any], source=None, where: str = "") -> Any:
    """Instantiate plug-in ``name`` of ``kind`` with ``options`` (validated)."""
    cls = plugin_class(kind, name, source, f"{where.rsplit('.', 1)[0]}.name" if where else "")
    where = where or f"{kind}.options"
    if hasattr(cls, "from_options"):
        return cls.from_options(dict(options), source, where)
    if getattr(cls, "Options", None) is not None:
        return cls(from_mapping(cls.Options, options, source, where))
    try:
        return cls(**dict(options))
    except TypeError as exc:
        raise ConfigError(source, where, dict(options), f"bad options for {name}: {exc}") from None


# ---- description --------------------------------------------------------------------------

@dataclass(frozen=True)
class OptionInfo:
    name: str
    default: Any
    unit: str
    allowed: str
    doc: str


def _allowed(meta: Mapping) -> str:
    if meta.get("choices"):
        return ", ".join(map(str, meta["choices"]))
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is None and hi is None:
        return ""
    left = "(" if meta.get("lo_open") else "["
    return f"{left}{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"


def option_infos(options_cls: type, prefix: str = "") -> list[OptionInfo]:
    """The fields of an options dataclass (nested tables flattened with dotted names)."""
    out = []
    hints = typing.get_type_hints(options_cls)
    for f in dataclasses.fields(options_cls):
        if not f.init:
            continue
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            out += option_infos(hint, f"{prefix}{f.name}.")
            continue
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = "(required)"
        out.append(OptionInfo(prefix + f.name, default, f.metadata.get("unit", ""),
                              _allowed(f.metadata), f.metadata.get("doc", "")))
    return out


def describe(kind: str, name: str) -> dict:
    """What ``vehsim info --plugin`` prints: summary, options, inputs, outputs, signals."""
    cls = plugin_class(kind, name)
    doc = (cls.__doc__ or "").strip()
    info: dict = {"name": name, "kind": kind, "class": f"{cls.__module__}:{cls.__qualname__}",
                  "summary": " ".join(doc.split("\n\n", 1)[0].split())}
    opts = getattr(cls, "Options", None)
    info["options"] = [dataclasses.asdict(o) for o in option_infos(opts)] if opts else []
    for attr in ("INPUTS", "OUTPUTS", "SIGNALS"):
        info[attr.lower()] = [dataclasses.asdict(s) for s in getattr(cls, attr, ())]
    if kind == "controller":
        info["accepts"] = [t.__name__ for t in getattr(cls, "ACCEPTS", ())]
        produces = getattr(cls, "PRODUCES", None)
        info["produces"] = produces.__name__ if produces else None
    return info


def kind_of(name: str) -> str | None:
    """The kind a registered plug-in name belongs to (None if not registered)."""
    for kind in GROUPS:
        if name in available(kind):
            return kind
    return None
