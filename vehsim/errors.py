"""Errors raised on bad input.

Every message names the file, the field, the offending value and what is allowed,
so a user can fix a scenario without reading the source. Values are shown cut to
:data:`MAX_SHOWN` characters (a 50 MB string in a scenario makes a short message).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

MAX_SHOWN = 200  # characters of a value (or field) shown in a message


def cut(text: str, limit: int = MAX_SHOWN) -> str:
    """``text``, or its first ``limit`` characters and "... (N chars)"."""
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} chars)"


def shown(value: Any) -> str:
    """The value as a message shows it: its repr, cut to :data:`MAX_SHOWN` characters
    (a repr that fails, e.g. of a structure nested too deeply, shows its type)."""
    if isinstance(value, str) and len(value) > MAX_SHOWN:   # no repr of all of it
        return f"{value[:MAX_SHOWN]!r}... ({len(value)} chars)"
    try:
        return cut(repr(value))
    except (RecursionError, ValueError):   # ValueError: an int of too many digits
        return f"<{type(value).__name__}>"


class ConfigError(ValueError):
    """A scenario, vehicle, road or tyre file holds a value vehsim cannot use."""

    def __init__(self, source: str | Path | None, field: str, value: Any, allowed: str):
        self.source = str(source) if source is not None else "<inline>"
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{self.source}: {cut(str(field))} = {shown(value)}: {cut(str(allowed), 2000)}")


class SimulationDiverged(RuntimeError):
    """The plant state left the physically meaningful range (NaN, runaway, lift-off)."""

    def __init__(self, time: float, cause: str):
        self.time = time
        self.cause = cause
        super().__init__(f"diverged at t = {time:.4f} s: {cause}")
