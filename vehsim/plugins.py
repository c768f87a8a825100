"""The plug-in registry: find a driver, estimator or controller layer by name, build it from
its options, and describe it (``vehsim list``, ``vehsim info --plugin``).

Plug-in names are defined once, as entry points in ``pyproject.toml`` (groups
``vehsim.drivers``, ``vehsim.estimators``, ``vehsim.controllers``); a third-party package
registers its own the same way. A scenario may also name a class by import path,
``package.module:Class``. The contract plug-ins are written against is
:mod:`vehsim.ecu_api`.

Only a class that satisfies the plug-in protocol is ever instantiated (:func:`check_protocol`;
a scenario naming ``os:system`` is a ConfigError, nothing is called). Naming
``package.module:Class`` imports that module, which runs its code, as installing a package
with entry points does. A plug-in class is built as ``Class(options)`` from its ``Options``
dataclass, validated (unknown keys, wrong types and out-of-range values are a ConfigError
naming the file and field); one with a ``from_options(table, source, where)`` classmethod
builds itself (a replay driver reading its trace file).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re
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


_REGISTERED: dict[str, dict[str, Any]] = {}   # group -> entry points, read once per process


def available(kind: str) -> dict[str, Any]:
    """Registered plug-ins of ``kind`` ('driver' | 'estimator' | 'controller'): name -> entry point.

    Read from the installed packages' metadata once per process (15 lookups a run cost 0.1 s):
    a package installed while a process runs is seen by the next one."""
    group = GROUPS[kind]
    if group not in _REGISTERED:
        _REGISTERED[group] = {ep.name: ep for ep in entry_points(group=group)}
    return dict(_REGISTERED[group])


_IMPORT_PATH = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")


def _load(what: str, load, source, where: str, name: str):
    """``load()`` (an import); what it raises becomes a ConfigError naming the field."""
    try:
        return load()
    except (ImportError, AttributeError) as exc:
        raise ConfigError(source, where, name, f"cannot import {what}: {exc}") from None
    except (Exception, SystemExit) as exc:  # noqa: BLE001 (the module's own code failed on import)
        raise ConfigError(source, where, name, f"cannot import {what}: importing it raised "
                          f"{type(exc).__name__}: {exc}") from None


def _import(target: str, source, where: str):
    """'package.module:Class' -> the object, for plug-ins not registered as entry points."""
    if not _IMPORT_PATH.match(target):
        raise ConfigError(source, where, target, "a registered plug-in name, or an absolute import "
                          "path package.module:Class")
    module, _, attr = target.partition(":")

    def load():
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
        return obj
    return _load("plug-in", load, source, where, target)


# what each kind declares besides Options, reset() and update()
_DECLARED = {"driver": (), "estimator": ("OUTPUTS",), "controller": ("ACCEPTS", "PRODUCES")}


def check_protocol(kind: str, obj, name: str, source, where: str) -> type:
    """``obj`` if it is a plug-in class of ``kind`` (:mod:`vehsim.ecu_api`): a class with
    typed ``Options``, ``reset`` and ``update``, and its declarations (an estimator's
    OUTPUTS, a layer's ACCEPTS and PRODUCES). Anything else is refused before it is called:
    a scenario must not make the loader call an arbitrary function."""
    if not inspect.isclass(obj):
        raise ConfigError(source, where, name, f"is a {type(obj).__name__}, not a class: a {kind} "
                          f"plug-in is a class with Options, rate_hz, reset() and update() "
                          f"(see vehsim.ecu_api)")
    missing = [m + "()" for m in ("reset", "update") if not callable(getattr(obj, m, None))]
    missing += [a for a in _DECLARED[kind] if not hasattr(obj, a)]
    options = getattr(obj, "Options", None)
    if not (inspect.isclass(options) and dataclasses.is_dataclass(options)):
        missing.append("Options (a frozen dataclass of param() fields)")
    if missing:
        raise ConfigError(source, where, name, f"not a vehsim {kind} plug-in: declare "
                          f"{', '.join(missing)} (see vehsim.ecu_api)")
    return obj


def plugin_class(kind: str, name: str, source=None, where: str = "") -> type:
    """The class of plug-in ``name`` of ``kind`` (a ConfigError naming the field if unknown or
    not a plug-in class)."""
    where = where or f"{kind}.name"
    if not isinstance(name, str):
        raise ConfigError(source, where, name, f"a registered {kind} name or package.module:Class")
    found = available(kind)
    if name in found:
        obj = _load(f"registered {kind}", found[name].load, source, where, name)
    elif ":" in name:
        obj = _import(name, source, where)
    else:
        raise ConfigError(source, where, name,
                          f"unknown {kind}; available: {', '.join(sorted(found)) or 'none'}")
    return check_protocol(kind, obj, name, source, where)


def create(kind: str, name: str, options: Mapping[str, Any], source=None, where: str = "") -> Any:
    """Instantiate plug-in ``name`` of ``kind`` with ``options`` (validated first; ``where``:
    the options' field, ``driver.options``)."""
    cls = plugin_class(kind, name, source, f"{where.rsplit('.', 1)[0]}.name" if where else "")
    where = where or f"{kind}.options"
    if hasattr(cls, "from_options"):
        return cls.from_options(dict(options), source, where)
    return cls(from_mapping(cls.Options, options, source, where))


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
