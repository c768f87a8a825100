"""Strict loading of frozen parameter dataclasses from TOML tables.

Parameters are frozen dataclasses whose fields carry their unit and allowed range in
``metadata`` (see :func:`param`). :func:`from_mapping` builds one from a TOML table and
rejects unknown keys, wrong types and out-of-range values with a :class:`ConfigError`
that names the file, the dotted field path, the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from vehsim.errors import ConfigError

T = TypeVar("T")


def param(default: Any = dataclasses.MISSING, *, unit: str = "", lo: float | None = None,
          hi: float | None = None, lo_open: bool = False, choices: tuple | None = None,
          doc: str = "") -> Any:
    """A dataclass field with unit, allowed range [lo, hi] (or (lo, hi] if lo_open) and doc."""
    meta = {"unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open, "choices": choices, "doc": doc}
    if isinstance(default, (list, dict, set)):
        raise TypeError("mutable default; use a tuple")
    return dataclasses.field(default=default, metadata=meta)


def load_toml(path: Path) -> dict:
    """Read a TOML file; a missing file or a syntax error becomes a ConfigError."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(path, "<file>", str(path), "file not found")
    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path, "<syntax>", str(exc), "valid TOML") from None


def _describe_range(meta: Mapping) -> str:
    lo, hi, unit = meta.get("lo"), meta.get("hi"), meta.get("unit") or ""
    left = "(" if meta.get("lo_open") else "["
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f"allowed {left}{lo_s}, {hi_s}] {unit}".rstrip()


def _check_number(value: Any, kind: type, where: str, source, meta: Mapping) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(source, where, value, f"must be a number ({_describe_range(meta)})")
    if kind is int:
        if isinstance(value, float) and not value.is_integer():
            raise ConfigError(source, where, value, "must be a whole number")
        value = int(value)
    else:
        value = float(value)
    if not math.isfinite(value):
        raise ConfigError(source, where, value, "must be finite")
    lo, hi = meta.get("lo"), meta.get("hi")
    below = lo is not None and (value <= lo if meta.get("lo_open") else value < lo)
    if below or (hi is not None and value > hi):
        raise ConfigError(source, where, value, _describe_range(meta))
    return value


def _convert(value: Any, hint: Any, where: str, source, meta: Mapping) -> Any:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None:
            return None
        return _convert(value, args[0], where, source, meta)
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, Mapping):
            raise ConfigError(source, where, value, f"must be a table of {hint.__name__} fields")
        return from_mapping(hint, value, source, where)
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(source, where, value, "must be an array")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{where}[{i}]", source, meta) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(source, where, value, f"must be an array of {len(args)} values")
        return tuple(_convert(v, a, f"{where}[{i}]", source, meta) for i, (v, a) in enumerate(zip(value, args)))
    if hint is float or hint is int:
        return _check_number(value, hint, where, source, meta)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(source, where, value, "must be true or false")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(source, where, value, "must be a string")
        choices = meta.get("choices")
        if choices and value not in choices:
            raise ConfigError(source, where, value, f"must be one of {', '.join(map(str, choices))}")
        return value
    if hint is dict or origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(source, where, value, "must be a table")
        return dict(value)
    return value


def from_mapping(cls: type[T], data: Mapping, source: str | Path | None = None, prefix: str = "") -> T:
    """Build the frozen dataclass ``cls`` from ``data``, validating every field."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in data:
        if key not in fields:
            where = f"{prefix}.{key}" if prefix else key
            raise ConfigError(source, where, data[key], f"unknown key; allowed: {', '.join(fields)}")
    kwargs = {}
    for name, f in fields.items():
        where = f"{prefix}.{name}" if prefix else name
        if name in data:
            kwargs[name] = _convert(data[name], hints[name], where, source, f.metadata)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(source, where, None, "required field is missing")
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if check is not None:
        check(source, prefix)
    return obj


def merge(base: Mapping, override: Mapping) -> dict:
    """Deep-merge ``override`` into a copy of ``base`` (tables merge, other values replace)."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def _path_keys(dotted: str) -> list[str | int]:
    """'a.b[1].c' or 'a.b.1.c' -> ['a', 'b', 1, 'c'] (an index selects an array element)."""
    keys: list[str | int] = []
    for part in dotted.split("."):
        name, _, rest = part.partition("[")
        if name:
            keys.append(int(name) if name.isdigit() else name)
        while rest:
            index, _, rest = rest.partition("]")
            if not index.isdigit():
                raise ConfigError(None, dotted, index, "an array index must be a whole number")
            keys.append(int(index))
            rest = rest.removeprefix("[")
    return keys


def set_path(table: dict, dotted: str, value: Any) -> None:
    """Set ``table['a']['b']['c'] = value`` for ``dotted = 'a.b.c'``, creating tables;
    ``estimators[0].options.x`` (or ``estimators.0.options.x``) sets a field of an array's
    element."""
    keys = _path_keys(dotted)
    node: Any = table
    for key, nxt in zip(keys[:-1], keys[1:]):
        if isinstance(key, int):
            if not isinstance(node, list) or not -len(node) <= key < len(node):
                raise ConfigError(None, dotted, value, f"no element {key} in this array")
            node = node[key]
        else:
            if not isinstance(node, dict):
                raise ConfigError(None, dotted, value, f"'{key}' is not in a table")
            node = node.setdefault(key, [] if isinstance(nxt, int) else {})
        if not isinstance(node, (dict, list)):
            raise ConfigError(None, dotted, value, f"'{key}' is not a table")
    last = keys[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or not -len(node) <= last < len(node):
            raise ConfigError(None, dotted, value, f"no element {last} in this array")
    elif not isinstance(node, dict):
        raise ConfigError(None, dotted, value, f"'{last}' is not in a table")
    node[last] = value
