"""Strict loading of frozen parameter dataclasses from TOML tables.

Parameters are frozen dataclasses whose fields carry their unit and allowed range in
``metadata`` (see :func:`param`). :func:`from_mapping` builds one from a TOML table and
rejects unknown keys, wrong types and out-of-range values with a :class:`ConfigError`
that names the file, the dotted field path, the value and what is allowed.

Field types: numbers, bool, str, dict, ``X | None``, nested dataclasses, tuples
(``tuple[float, float]`` a fixed-length array, ``tuple[X, ...]`` any length), ``Literal``
values, and tagged unions ``A | B``: dataclasses that each have a ``Literal`` field (the
tag, e.g. ``kind: Literal["step"]``), chosen by the tag's value in the table.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from vehsim.errors import ConfigError
from vehsim.paths import is_file

T = TypeVar("T")


class _Missing:
    """The value of a required key that is absent (shown as <missing> in messages)."""

    def __repr__(self) -> str:
        return "<missing>"


MISSING = _Missing()


def param(default: Any = dataclasses.MISSING, *, unit: str = "", lo: float | None = None,
          hi: float | None = None, lo_open: bool = False, hi_open: bool = False,
          finite: bool = True, choices: tuple | None = None, key: str | None = None,
          single: bool = False, min_items: int = 0, doc: str = "") -> Any:
    """A dataclass field with unit, allowed range [lo, hi] (``lo_open``/``hi_open``: open at
    that end), ``choices`` for strings, and doc.

    ``finite=False`` also admits +-inf (within the range); NaN is never admitted. ``key``
    is the TOML key when it cannot be the field's name (``class``). For arrays
    (``tuple[X, ...]``): ``min_items``, and ``single``: a lone table stands for an array of
    one (``[height]`` as well as ``[[height]]``). Range and unit apply to every element.
    """
    meta = {"unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open,
            "finite": finite, "choices": choices, "key": key, "single": single,
            "min_items": min_items, "doc": doc}
    if isinstance(default, (list, dict, set)):
        raise TypeError("mutable default; use a tuple")
    return dataclasses.field(default=default, metadata=meta)


def field_path(prefix: str, key: str) -> str:
    """The dotted path of ``key`` in the table at ``prefix`` ("" at the top)."""
    return f"{prefix}.{key}" if prefix else key


MAX_DEPTH = 32  # levels of nested tables and arrays in a file (deeper: a ConfigError)


def load_toml(path: Path) -> dict:
    """Read a TOML file; a missing or unreadable file, text that is not UTF-8, a syntax
    error (a duplicate key named) or nesting deeper than :data:`MAX_DEPTH` becomes a
    ConfigError. The file's text is never echoed beyond a key's name."""
    path = Path(path)
    if not is_file(path):
        raise ConfigError(path, "<file>", str(path), "file not found")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(path, "<file>", str(path), f"a readable file ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise ConfigError(path, "<encoding>", f"byte 0x{raw[exc.start]:02x} on line {line}",
                          "UTF-8 text (a TOML file is UTF-8)") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        twice = _key_given_twice(str(exc), text)
        if twice:
            raise ConfigError(path, twice[0], f"given twice (line {twice[1]})",
                              "valid TOML: each key once in its table") from None
        raise ConfigError(path, "<syntax>", str(exc), "valid TOML") from None
    except RecursionError:
        raise ConfigError(path, "<syntax>", "nested too deeply",
                          f"at most {MAX_DEPTH} levels of nested tables and arrays") from None
    check_depth(data, path)
    return data


_AT_LINE = re.compile(r"\(at line (\d+), column \d+\)")
_KEY = r"(?:[A-Za-z0-9_-]+|\"[^\"]*\"|'[^']*')"
_KEY_LINE = re.compile(rf"^\s*({_KEY}(?:\s*\.\s*{_KEY})*)\s*=")
_HEADER = re.compile(rf"^\s*\[\[?\s*({_KEY}(?:\s*\.\s*{_KEY})*)\s*\]")


def _key_given_twice(message: str, text: str) -> tuple[str, int] | None:
    """(dotted key, line) of a key given twice (tomllib: "Cannot overwrite a value", which
    names the line only), the key under its table header; None for other syntax errors."""
    if not message.startswith("Cannot overwrite"):
        return None
    lines = text.splitlines()
    m = _AT_LINE.search(message)
    n = int(m.group(1)) - 1 if m else len(lines) - 1    # else: "at end of document"
    key = _KEY_LINE.match(lines[n]) if 0 <= n < len(lines) else None
    if key is None:
        return None
    header = next((h.group(1) for h in map(_HEADER.match, reversed(lines[:n])) if h), "")
    name = re.sub(r"\s*\.\s*", ".", key.group(1))
    return field_path(re.sub(r"\s*\.\s*", ".", header), name), n + 1


def check_depth(value: Any, source, where: str = "", limit: int = MAX_DEPTH) -> None:
    """ConfigError if tables and arrays in ``value`` nest deeper than ``limit`` levels
    (loading code recurses over them; a file of 500 levels is no scenario)."""
    stack = [(value, where, 0)]
    while stack:
        node, path, depth = stack.pop()
        if depth > limit:
            raise ConfigError(source, path or "<top>", f"<{depth} levels deep>",
                              f"at most {limit} levels of nested tables and arrays")
        if isinstance(node, Mapping):
            stack.extend((v, field_path(path, str(k)), depth + 1) for k, v in node.items())
        elif isinstance(node, (list, tuple)):
            stack.extend((v, f"{path}[{i}]", depth + 1) for i, v in enumerate(node))


def _describe_range(meta: Mapping) -> str:
    lo, hi, unit = meta.get("lo"), meta.get("hi"), meta.get("unit") or ""
    finite = meta.get("finite", True)  # then an unbounded end is open: (-inf, inf)
    left = "(" if meta.get("lo_open") or (lo is None and finite) else "["
    right = ")" if meta.get("hi_open") or (hi is None and finite) else "]"
    lo_s = "-inf" if lo is None else (str(lo) if isinstance(lo, int) else f"{lo:g}")
    hi_s = "inf" if hi is None else (str(hi) if isinstance(hi, int) else f"{hi:g}")
    return f"allowed {left}{lo_s}, {hi_s}{right} {unit}".rstrip()


def _check_number(value: Any, kind: type, where: str, source, meta: Mapping) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(source, where, value, f"must be a number ({_describe_range(meta)})")
    if kind is int:
        if isinstance(value, float) and not value.is_integer():
            raise ConfigError(source, where, value, f"must be a whole number ({_describe_range(meta)})")
        value = int(value)
    else:
        value = float(value)
    if math.isnan(value) or (math.isinf(value) and meta.get("finite", True)):
        raise ConfigError(source, where, value, "must be finite")
    lo, hi = meta.get("lo"), meta.get("hi")
    below = lo is not None and (value <= lo if meta.get("lo_open") else value < lo)
    above = hi is not None and (value >= hi if meta.get("hi_open") else value > hi)
    if below or above:
        raise ConfigError(source, where, value, _describe_range(meta))
    return value


def _tag(cls: type) -> tuple[str, tuple]:
    """The tag of a tagged-union member: its Literal field's name and values."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if typing.get_origin(hints[f.name]) is typing.Literal:
            return f.metadata.get("key") or f.name, typing.get_args(hints[f.name])
    raise TypeError(f"{cls.__name__} is in a tagged union but has no Literal field")


def _literal_index(value: Any, allowed: tuple) -> int | None:
    """Position of ``value`` in ``allowed``, of the same type (True is not 1), or None."""
    return next((i for i, a in enumerate(allowed) if type(a) is type(value) and a == value), None)


def _convert_tagged(value: Any, members: list[type], where: str, source) -> Any:
    """A table of one of the dataclasses ``members``, picked by the value of their tag."""
    if not isinstance(value, Mapping):
        raise ConfigError(source, where, value, "must be a table")
    key = _tag(members[0])[0]
    choices = [(v, m) for m in members for v in _tag(m)[1]]  # (tag value, member)
    allowed = "must be one of " + ", ".join(str(v) for v, _ in choices)
    if key not in value:
        raise ConfigError(source, field_path(where, key), MISSING, f"required field is missing; {allowed}")
    i = _literal_index(value[key], tuple(v for v, _ in choices))
    if i is None:
        raise ConfigError(source, field_path(where, key), value[key], allowed)
    return from_mapping(choices[i][1], value, source, where)


def _convert(value: Any, hint: Any, where: str, source, meta: Mapping) -> Any:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None:
            return None
        if len(args) > 1 and all(dataclasses.is_dataclass(a) for a in args):
            return _convert_tagged(value, args, where, source)
        return _convert(value, args[0], where, source, meta)
    if origin is typing.Literal:
        allowed = typing.get_args(hint)
        if _literal_index(value, allowed) is None:
            raise ConfigError(source, where, value, f"must be one of {', '.join(map(str, allowed))}")
        return value
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, Mapping):
            raise ConfigError(source, where, value, f"must be {_describe(hint, meta)}")
        return from_mapping(hint, value, source, where)
    if origin is tuple:
        args = typing.get_args(hint)
        item_meta = {**meta, "single": False, "min_items": 0}  # those are the array's own
        if len(args) == 2 and args[1] is Ellipsis:
            if meta.get("single") and isinstance(value, Mapping):
                return (_convert(value, args[0], where, source, item_meta),)
            if not isinstance(value, (list, tuple)):
                raise ConfigError(source, where, value,
                                  "must be a table or an array of tables" if meta.get("single") else "must be an array")
            if len(value) < meta.get("min_items", 0):
                doc = f" ({meta['doc']})" if meta.get("doc") else ""
                raise ConfigError(source, where, value, f"must be an array of at least {meta['min_items']} items{doc}")
            return tuple(_convert(v, args[0], f"{where}[{i}]", source, item_meta) for i, v in enumerate(value))
        if not isinstance(value, (list, tuple)):
            raise ConfigError(source, where, value, "must be an array")
        if len(value) != len(args):
            doc = f": {meta['doc']}" if meta.get("doc") else ""
            raise ConfigError(source, where, value, f"must be an array of {len(args)} values{doc}")
        return tuple(_convert(v, a, f"{where}[{i}]", source, item_meta)
                     for i, (v, a) in enumerate(zip(value, args)))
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


def _describe(hint: Any, meta: Mapping) -> str:
    """What a field takes, for the message about its missing value."""
    if dataclasses.is_dataclass(hint):
        return "a table with keys " + ", ".join(f.metadata.get("key") or f.name for f in dataclasses.fields(hint))
    if typing.get_origin(hint) is typing.Literal:
        return "one of " + ", ".join(map(str, typing.get_args(hint)))
    if hint in (float, int):
        return _describe_range(meta)
    if meta.get("choices"):
        return "one of " + ", ".join(map(str, meta["choices"]))
    return meta.get("doc") or ""


def from_mapping(cls: type[T], data: Mapping, source: str | Path | None = None, prefix: str = "") -> T:
    """Build the frozen dataclass ``cls`` from ``data``, validating every field.

    After the fields, ``cls.validate(source, prefix)`` runs if it exists (cross-field checks).
    """
    hints = typing.get_type_hints(cls)
    fields = {f.metadata.get("key") or f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in data:
        if key not in fields:
            tag = [f"{k} \"{data[k]}\"" for k, f in fields.items()
                   if k in data and typing.get_origin(hints[f.name]) is typing.Literal]
            what = f" for {tag[0]}" if tag else ""
            raise ConfigError(source, field_path(prefix, key), data[key],
                              f"unknown key{what}; allowed: {', '.join(fields)}")
    kwargs = {}
    for key, f in fields.items():
        where = field_path(prefix, key)
        if key in data:
            kwargs[f.name] = _convert(data[key], hints[f.name], where, source, f.metadata)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            what = _describe(hints[f.name], f.metadata)
            raise ConfigError(source, where, MISSING, "required field is missing" + (f"; {what}" if what else ""))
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


_PATH_PART = re.compile(r"([A-Za-z0-9_-]*)((?:\[\d+\])*)")


def _path_keys(dotted: str, source=None) -> list[str | int]:
    """'a.b[1].c' or 'a.b.1.c' -> ['a', 'b', 1, 'c'] (an index selects an array element)."""
    keys: list[str | int] = []
    for part in dotted.split("."):
        m = _PATH_PART.fullmatch(part)
        if not part or m is None:
            raise ConfigError(source, dotted, part, "a dotted key path such as initial.speed_kph or "
                              "estimators[0].options.x (names of letters, digits, '_', '-'; "
                              "an array index a whole number)")
        name, indices = m.groups()
        if name:
            keys.append(int(name) if name.isdigit() else name)
        keys.extend(int(i) for i in re.findall(r"\d+", indices))
    return keys


def set_path(table: dict, dotted: str, value: Any, source=None) -> None:
    """Set ``table['a']['b']['c'] = value`` for ``dotted = 'a.b.c'``, creating tables;
    ``estimators[0].options.x`` (or ``estimators.0.options.x``) sets a field of an array's
    element. ``source``: the file ``table`` came from, for error messages."""
    keys = _path_keys(dotted, source)
    node: Any = table
    for key, nxt in zip(keys[:-1], keys[1:]):
        if isinstance(key, int):
            if not isinstance(node, list) or not -len(node) <= key < len(node):
                raise ConfigError(source, dotted, value, f"no element {key} in this array")
            node = node[key]
        else:
            if not isinstance(node, dict):
                raise ConfigError(source, dotted, value, f"'{key}' is not in a table")
            node = node.setdefault(key, [] if isinstance(nxt, int) else {})
        if not isinstance(node, (dict, list)):
            raise ConfigError(source, dotted, value, f"'{key}' is not a table")
    last = keys[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or not -len(node) <= last < len(node):
            raise ConfigError(source, dotted, value, f"no element {last} in this array")
    elif not isinstance(node, dict):
        raise ConfigError(source, dotted, value, f"'{last}' is not in a table")
    node[last] = value
