"""Reader for TNO / ADAMS tyre property files (``.tir``).

A ``.tir`` file is an INI-like text file::

    [MDI_HEADER]
    FILE_TYPE                ='tir'
    $---------------------------------------------------------------- units
    [UNITS]
    LENGTH                   ='meter'
    ...
    [LONGITUDINAL_COEFFICIENTS]
    PCX1                     = 1.65        $Shape factor Cfx for longitudinal force

Rules implemented here (those of MFeval 4.3.1 ``readTIR`` and the TNO format):

* sections ``[NAME]`` and keys are case-insensitive (stored upper-case);
* ``$`` and ``!`` start a comment, except inside a quoted string;
* values are numbers (``1.5``, ``-2e-3``, Fortran ``1.5D-3``) or strings
  (``'meter'``, ``"LEFT"``, or a bare word such as ``LEFT``);
* CRLF, LF and CR line endings are accepted;
* table sections (``[SHAPE]``: a ``{radial width}`` header then rows of
  numbers) are kept as tables;
* the file's text is never echoed in an error beyond the value of a key vehsim knows (a
  path may name, or link to, some other file): a malformed line is reported by its number;
  a file with NUL bytes is not a text file;
* ``[UNITS]`` must be SI (meter, newton, radian, kilogram, second, pascal, in
  any of their usual spellings).  Converting a non-SI file would need the
  physical dimension of every one of the ~280 coefficients (many are
  dimensionless, some are per-unit-of-something), so a non-SI file is rejected
  with a :class:`~vehsim.errors.ConfigError` naming the file, key and value
  rather than being silently misread.

``FITTYP`` selects the Magic Formula version: 5, 6, 21 = MF 5.2 / PAC2002,
61 = MF 6.1, 62 = MF 6.2.  Any other value (or none) is a ConfigError.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

from vehsim.errors import ConfigError

from .mfeval_defaults import PARAMETERS, STRING_DEFAULTS

Value = Union[float, str]

#: FITTYP -> Magic Formula version string.
FITTYP_VERSIONS: dict[int, str] = {5: "5.2", 6: "5.2", 21: "5.2", 61: "6.1", 62: "6.2"}

#: Accepted spellings of the SI unit for each [UNITS] key (compared lower-case).
SI_UNITS: dict[str, tuple[str, ...]] = {
    "LENGTH": ("meter", "meters", "metre", "metres", "m"),
    "FORCE": ("newton", "newtons", "n"),
    "ANGLE": ("radian", "radians", "rad"),
    "MASS": ("kg", "kilogram", "kilograms", "kilogramme"),
    "TIME": ("second", "seconds", "sec", "s"),
    "PRESSURE": ("pascal", "pascals", "pa", "n/m^2", "n/m**2", "n/m2"),
}

#: Sections whose body is a table of numbers rather than KEY = value lines.
TABLE_SECTIONS = frozenset({"SHAPE"})

#: Keys whose bad value an error message shows (others: withheld, see the module docstring).
KNOWN_KEYS = frozenset(k for k, _, _ in PARAMETERS) | frozenset(STRING_DEFAULTS) | frozenset(SI_UNITS)

_KEY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_SECTION_RE = re.compile(r"^\[\s*([A-Za-z0-9_ ]+?)\s*\]$")
_NUMBER_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?$")


@dataclass(frozen=True)
class TirFile:
    """Parsed content of one ``.tir`` file.

    ``sections`` maps the upper-case section name to ``{KEY: value}`` (numbers
    as float, strings without their quotes); ``tables`` maps table sections
    (e.g. ``SHAPE``) to their rows of numbers.
    """

    path: Path
    sections: dict[str, dict[str, Value]]
    tables: dict[str, list[list[float]]] = field(default_factory=dict)

    def get(self, section: str, key: str, default: Value | None = None) -> Value | None:
        """Value of ``[section] key`` (case-insensitive), or ``default``."""
        return self.sections.get(section.upper(), {}).get(key.upper(), default)

    def find(self, key: str) -> Value | None:
        """Value of ``key`` in whichever section defines it (first wins)."""
        key = key.upper()
        for sec in self.sections.values():
            if key in sec:
                return sec[key]
        return None

    def flat(self) -> dict[str, Value]:
        """All parameters in one dict, named as MFeval's readTIR names them.

        readTIR reads every section into one structure; the only clash in the
        standard format is ``MASS``, which is the mass unit in ``[UNITS]`` and
        the tyre mass in ``[INERTIA]``: the latter becomes ``MASS1``.
        """
        out: dict[str, Value] = {}
        for name, sec in self.sections.items():
            for key, value in sec.items():
                if name == "INERTIA" and key == "MASS":
                    out["MASS1"] = value
                elif name == "UNITS" and key == "MASS":
                    out["MASS"] = value
                else:
                    out[key] = value
        return out

    @property
    def fittyp(self) -> int:
        return int(self.find("FITTYP"))  # validated by read_tir

    @property
    def version(self) -> str:
        return FITTYP_VERSIONS[self.fittyp]


class Withheld:
    """A piece of the file in a message, shown by its length only."""

    def __init__(self, text: str):
        self.n = len(text)

    def __repr__(self) -> str:
        return f"<{self.n} characters, not shown>"


def _first_unquoted(text: str, chars: str) -> int:
    """Index of the first character of ``chars`` outside quotes, or -1."""
    quote = None
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch in chars:
            return i
    return -1


def _strip_comment(text: str) -> str:
    """Remove a trailing ``$`` or ``!`` comment that is not inside quotes."""
    i = _first_unquoted(text, "$!")
    return text if i < 0 else text[:i]


def _split_assignment(text: str) -> tuple[str, str] | None:
    """Split ``KEY = value`` at the first ``=`` outside quotes."""
    i = _first_unquoted(text, "=")
    return None if i < 0 else (text[:i], text[i + 1:])


def _parse_value(raw: str, path: Path, where: str, known: bool = True) -> Value:
    """A number or a string; a ConfigError shows ``raw`` only for a ``known`` key."""
    raw = raw.strip()
    try:
        return _value(raw, path, where)
    except ConfigError as exc:
        if known:
            raise
        raise ConfigError(path, where, Withheld(raw), exc.allowed) from None


def _value(raw: str, path: Path, where: str) -> Value:
    if not raw:
        raise ConfigError(path, where, raw, "a number or a quoted string (the value is empty)")
    if raw[0] in "'\"":
        q = raw[0]
        if len(raw) < 2 or raw[-1] != q or q in raw[1:-1]:
            raise ConfigError(path, where, raw, f"a string closed by a matching {q} quote")
        return raw[1:-1].strip()
    if _NUMBER_RE.match(raw):
        value = float(raw.replace("d", "e").replace("D", "e"))
        if not math.isfinite(value):
            raise ConfigError(path, where, raw, "a finite number")
        return value
    low = raw.lower()
    if low in ("nan", "inf", "+inf", "-inf", "infinity"):
        raise ConfigError(path, where, raw, "a finite number")
    # A bare word (e.g. TYRESIDE = LEFT) is a string; anything with blanks or
    # quotes in it is not a value we can interpret.
    if re.match(r"^[A-Za-z_][A-Za-z0-9_.\-]*$", raw):
        return raw
    raise ConfigError(path, where, raw, "a number or a quoted string")


def _is_row(body: str) -> bool:
    """A line of a table section: numbers only."""
    return all(_NUMBER_RE.match(t) for t in body.split())


def _check_units(path: Path, units: dict[str, Value]) -> None:
    for key, value in units.items():
        allowed = SI_UNITS.get(key)
        if allowed is None:
            continue  # a unit vehsim never uses (e.g. TEMPERATURE): irrelevant
        if not isinstance(value, str) or value.strip().lower() not in allowed:
            raise ConfigError(
                path, f"[UNITS] {key}", value,
                f"SI only, one of {', '.join(repr(a) for a in allowed)} "
                "(vehsim does not convert non-SI property files; convert the file)")


def read_tir(path: str | Path) -> TirFile:
    """Parse a ``.tir`` file.  Raises :class:`ConfigError` on any problem."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(path, "file", str(path), "an existing .tir tyre property file") from None
    except OSError as exc:
        raise ConfigError(path, "file", str(path), f"a readable file ({exc.strerror})") from None
    except ValueError:     # a NUL byte in the name
        raise ConfigError(path, "file", str(path), "a file name without NUL bytes") from None
    if b"\0" in raw:
        raise ConfigError(path, "file", str(path), "a text file (it holds NUL bytes)")
    text = raw.decode("utf-8", errors="replace")   # bytes that are not UTF-8: harmless in comments

    sections: dict[str, dict[str, Value]] = {}
    tables: dict[str, list[list[float]]] = {}
    current: str | None = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip().lstrip("\ufeff")
        if not stripped or stripped[0] in "$!":
            continue
        body = _strip_comment(stripped).strip()
        if not body:
            continue
        m = _SECTION_RE.match(body)
        if m:
            current = m.group(1).strip().upper().replace(" ", "_")
            sections.setdefault(current, {})
            continue
        where = f"line {lineno}" + (f" [{current}]" if current else "")
        if current is None:
            raise ConfigError(path, where, Withheld(stripped), "a [SECTION] header before any KEY = value line")
        parts = _split_assignment(body)
        if parts is None:
            if current in TABLE_SECTIONS or body.startswith("{"):
                if body.startswith("{"):
                    continue  # table header such as {radial width}
                if not _is_row(body):
                    raise ConfigError(path, where, Withheld(stripped), "a row of finite numbers in a table section")
                tables.setdefault(current, []).append([_value(t, path, where) for t in body.split()])
                continue
            raise ConfigError(path, where, Withheld(stripped),
                              "KEY = value (a '$' or '!' comment, a [SECTION] or a blank line)")
        key, value = parts[0].strip(), parts[1]
        if not _KEY_RE.match(key):
            raise ConfigError(path, where, Withheld(key), "a parameter name made of letters, digits and '_'")
        key = key.upper()
        if key in sections[current]:
            raise ConfigError(path, f"[{current}] {key}", Withheld(value), f"given once per section ({where})")
        sections[current][key] = _parse_value(value, path, f"[{current}] {key}", key in KNOWN_KEYS)

    if "UNITS" in sections:
        _check_units(path, sections["UNITS"])

    tir = TirFile(path=path, sections=sections, tables=tables)
    fittyp = tir.find("FITTYP")
    if fittyp is None:
        raise ConfigError(path, "[MODEL] FITTYP", None,
                          "FITTYP must be given: 5, 6 or 21 (MF 5.2 / PAC2002), 61 (MF 6.1) or 62 (MF 6.2)")
    if isinstance(fittyp, str) or fittyp != int(fittyp) or int(fittyp) not in FITTYP_VERSIONS:
        raise ConfigError(path, "[MODEL] FITTYP", fittyp,
                          "one of 5, 6, 21 (MF 5.2 / PAC2002), 61 (MF 6.1) or 62 (MF 6.2)")
    return tir
