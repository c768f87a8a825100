"""The road's TOML schema: one frozen dataclass per table, read by :func:`vehsim.config.from_mapping`.

Each zone and height table is tagged by ``kind``; its ``validate`` does the cross-field
checks and ``build()`` gives the primitive of :mod:`vehsim.road.primitives` (SI units, rad;
``*_deg`` keys converted here, at the config edge). Schema (m, cycles/m, m^3; an angle key
X is given as X_deg or X_rad, default 0)::

    name = "..."            # default: file stem ("inline" with field_prefix)
    description = "..."     # optional
    [friction]  base = mu                              # required, mu in [0, 2]
    [[friction.zones]]  kind = "split"    point = [x, y], heading, left, right
                        kind = "step"     x0, x1 = inf, mu            (x0 <= x < x1)
                        kind = "rect"     x0, x1, y0, y1, mu          (+/-inf allowed)
                        kind = "polygon"  vertices = [[x, y], ...] (>= 3, simple), mu
    [height]  kind = "flat"
              kind = "grade"       grade_pct | angle, heading, point = [0, 0],
                                   start (s where it begins; none: everywhere), transition = 0
              kind = "sine_bumps"  amplitude, wavelength, x_start, x_end,
                                   side = "both"|"left"|"right", y_center = 0, edge = 0.1
              kind = "iso8608"     class = "A".."H" | gd_n0, seed, length, resolution = 0.02,
                                   waviness = 2, band = [0.01, 10], start = 0, taper = 5,
                                   tracks = "independent"|"identical", track_width = 1.6,
                                   y_center = 0

``[height]`` holds one component, ``[[height]]`` a list (summed); likewise one
``[friction.zones]`` table or an array of them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from vehsim.config import MISSING, field_path, param
from vehsim.errors import ConfigError

from .geometry import polygon_problem
from .iso8608 import ISO8608_CLASSES
from .kernel import SIDES
from .primitives import Grade, Iso8608, PolygonZone, RectZone, SineBumps, SplitZone, StepZone

MU_MIN, MU_MAX = 0.0, 2.0
_POINT = "[x, y] in m, two finite numbers"


def _mu(default: Any = dataclasses.MISSING) -> Any:
    """A friction coefficient field, in [MU_MIN, MU_MAX]."""
    return param(default, lo=MU_MIN, hi=MU_MAX)


def _angle(deg: float | None, rad: float | None) -> float:
    """An angle given as X_deg or X_rad (default 0) [rad]."""
    return math.radians(deg) if deg is not None else (0.0 if rad is None else rad)


def _not_both(source, prefix: str, name: str, deg: float | None, rad: float | None) -> None:
    if deg is not None and rad is not None:
        raise ConfigError(source, field_path(prefix, f"{name}_rad"), rad,
                          f"give {name}_deg or {name}_rad, not both")


def _above(source, prefix: str, key: str, value: float, low_key: str, low: float, unit: str = "m") -> None:
    """``value`` (of ``key``) must exceed ``low`` (of ``low_key``)."""
    if not value > low:
        raise ConfigError(source, field_path(prefix, key), value,
                          f"must be > {low_key} = {low:g} {unit} (inf allowed)")


# --- friction zones -----------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class SplitTable:
    """``kind = "split"``: ``left`` mu left of the directed line through ``point`` with
    ``heading``, ``right`` mu elsewhere."""

    kind: Literal["split"]
    point: tuple[float, float] = param((0.0, 0.0), unit="m", doc=_POINT)
    heading_deg: float | None = param(None, unit="deg")
    heading_rad: float | None = param(None, unit="rad")
    left: float = _mu()
    right: float = _mu()

    def validate(self, source, prefix):
        _not_both(source, prefix, "heading", self.heading_deg, self.heading_rad)

    def build(self) -> SplitZone:
        return SplitZone(self.point, _angle(self.heading_deg, self.heading_rad), self.left, self.right)


@dataclass(frozen=True, kw_only=True)
class StepTable:
    """``kind = "step"``: ``mu`` for x0 <= x < x1 (x1 = inf: to the end)."""

    kind: Literal["step"]
    x0: float = param(unit="m")
    x1: float = param(math.inf, unit="m", finite=False, doc="> x0")
    mu: float = _mu()

    def validate(self, source, prefix):
        _above(source, prefix, "x1", self.x1, "x0", self.x0)

    def build(self) -> StepZone:
        return StepZone(self.x0, self.x1, self.mu)


@dataclass(frozen=True, kw_only=True)
class RectTable:
    """``kind = "rect"``: ``mu`` in x0 <= x < x1, y0 <= y < y1 (bounds may be infinite)."""

    kind: Literal["rect"]
    x0: float = param(unit="m", hi=math.inf, hi_open=True, finite=False)
    x1: float = param(unit="m", finite=False, doc="> x0")
    y0: float = param(unit="m", hi=math.inf, hi_open=True, finite=False)
    y1: float = param(unit="m", finite=False, doc="> y0")
    mu: float = _mu()

    def validate(self, source, prefix):
        _above(source, prefix, "x1", self.x1, "x0", self.x0)
        _above(source, prefix, "y1", self.y1, "y0", self.y0)

    def build(self) -> RectZone:
        return RectZone(self.x0, self.x1, self.y0, self.y1, self.mu)


_POLYGON = "[x, y] points in m forming a simple polygon"


@dataclass(frozen=True, kw_only=True)
class PolygonTable:
    """``kind = "polygon"``: ``mu`` inside a simple polygon of >= 3 ``vertices``."""

    kind: Literal["polygon"]
    vertices: tuple[tuple[float, float], ...] = param(unit="m", min_items=3, doc=_POLYGON)
    mu: float = _mu()

    def validate(self, source, prefix):
        problem = polygon_problem(np.array(self.vertices, dtype=float))
        if problem:
            raise ConfigError(source, field_path(prefix, "vertices"), [list(v) for v in self.vertices],
                              f"an array of >= 3 {_POLYGON} ({problem})")

    def build(self) -> PolygonZone:
        return PolygonZone(self.vertices, self.mu)


ZoneTable = SplitTable | StepTable | RectTable | PolygonTable


# --- height components --------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class FlatTable:
    """``kind = "flat"``: nothing (z = 0)."""

    kind: Literal["flat"]

    def build(self) -> None:
        return None


@dataclass(frozen=True, kw_only=True)
class GradeTable:
    """``kind = "grade"``: ``grade_pct`` or ``angle`` along ``heading`` from ``point``;
    everywhere, or from s = ``start`` after a vertical curve of length ``transition``."""

    kind: Literal["grade"]
    grade_pct: float | None = param(None, unit="%", lo=-100.0, hi=100.0)
    angle_deg: float | None = param(None, unit="deg", lo=-45.0, hi=45.0)
    angle_rad: float | None = param(None, unit="rad", lo=-math.pi / 4, hi=math.pi / 4)
    heading_deg: float | None = param(None, unit="deg")
    heading_rad: float | None = param(None, unit="rad")
    point: tuple[float, float] = param((0.0, 0.0), unit="m", doc=_POINT)
    start: float | None = param(None, unit="m", doc="s where the grade begins (none: everywhere)")
    transition: float | None = param(None, unit="m", lo=0.0, doc="vertical curve length (default 0)")

    def validate(self, source, prefix):
        _not_both(source, prefix, "angle", self.angle_deg, self.angle_rad)
        _not_both(source, prefix, "heading", self.heading_deg, self.heading_rad)
        has_angle = self.angle_deg is not None or self.angle_rad is not None
        if (self.grade_pct is not None) == has_angle:
            raise ConfigError(source, field_path(prefix, "grade_pct"),
                              MISSING if self.grade_pct is None else self.grade_pct,
                              "give exactly one of grade_pct (in [-100, 100] %) or angle_deg / "
                              "angle_rad (|angle| <= 45 deg)")
        if self.start is None and self.transition is not None:
            raise ConfigError(source, field_path(prefix, "transition"), self.transition,
                              "only with start (the grade begins at s = start)")

    def build(self) -> Grade:
        g = (self.grade_pct / 100.0 if self.grade_pct is not None
             else math.tan(_angle(self.angle_deg, self.angle_rad)))
        return Grade(g, _angle(self.heading_deg, self.heading_rad), self.point, self.start,
                     0.0 if self.transition is None else self.transition)


@dataclass(frozen=True, kw_only=True)
class SineBumpsTable:
    """``kind = "sine_bumps"``: whole bumps of ``wavelength`` from ``x_start`` up to ``x_end``."""

    kind: Literal["sine_bumps"]
    amplitude: float = param(unit="m", lo=0.0, hi=1.0)
    wavelength: float = param(unit="m", lo=0.0, lo_open=True, hi=1000.0)
    x_start: float = param(unit="m")
    x_end: float = param(unit="m", doc=">= x_start + wavelength")
    side: str = param("both", choices=tuple(SIDES))
    y_center: float = param(0.0, unit="m")
    edge: float = param(0.1, unit="m", lo=0.0, lo_open=True, hi=10.0)

    def validate(self, source, prefix):
        if not self.x_end >= self.x_start + self.wavelength:
            raise ConfigError(source, field_path(prefix, "x_end"), self.x_end,
                              f"at least one whole bump: >= x_start + wavelength = "
                              f"{self.x_start + self.wavelength:g} m")

    def build(self) -> SineBumps:
        # Whole bumps only, so z and slope end at zero: x_end snaps down to a whole wavelength.
        count = math.floor((self.x_end - self.x_start) / self.wavelength + 1e-9)
        return SineBumps(self.amplitude, self.wavelength, self.x_start, self.x_start + count * self.wavelength,
                         self.side, self.y_center, self.edge)


@dataclass(frozen=True, kw_only=True)
class Iso8608Table:
    """``kind = "iso8608"``: a seeded ISO 8608 profile of ``class`` or ``gd_n0``."""

    kind: Literal["iso8608"]
    iso_class: str | None = param(None, key="class", choices=tuple(ISO8608_CLASSES))
    gd_n0: float | None = param(None, unit="m^3", lo=0.0, lo_open=True, hi=1.0)
    seed: int = param(lo=0, hi=2**63 - 1)
    length: float = param(unit="m", lo=10.0, hi=100_000.0)
    resolution: float = param(0.02, unit="m", lo=0.001, hi=1.0)
    waviness: float = param(2.0, lo=0.5, hi=4.0)
    band: tuple[float, float] = param((0.01, 10.0), unit="cycles/m")
    start: float = param(0.0, unit="m")
    taper: float = param(5.0, unit="m", lo=0.0, doc="<= length / 4")
    tracks: str = param("independent", choices=("independent", "identical"))
    track_width: float = param(1.6, unit="m", lo=0.5, hi=5.0)
    y_center: float = param(0.0, unit="m")

    def validate(self, source, prefix):
        if (self.iso_class is None) == (self.gd_n0 is None):
            raise ConfigError(source, field_path(prefix, "class"),
                              MISSING if self.iso_class is None else self.iso_class,
                              'give exactly one of class ("A".."H") or gd_n0 (m^3)')
        n_lo, n_hi = self.band
        if not 1.0 / self.length <= n_lo < n_hi <= 0.5 / self.resolution + 1e-12:
            raise ConfigError(source, field_path(prefix, "band"), list(self.band),
                              f"[n_min, n_max] cycles/m with 1/length <= n_min < n_max <= 1/(2 resolution)"
                              f" = [{1 / self.length:g}, {0.5 / self.resolution:g}]")
        if self.length / self.resolution > 2_000_000:
            raise ConfigError(source, field_path(prefix, "resolution"), self.resolution,
                              f"length / resolution <= 2e6 samples (length {self.length:g} m)")
        if self.taper > self.length / 4:
            raise ConfigError(source, field_path(prefix, "taper"), self.taper,
                              f"allowed [0, {self.length / 4:g}] m (length / 4)")

    def build(self) -> Iso8608:
        gd = ISO8608_CLASSES[self.iso_class] if self.iso_class else self.gd_n0
        return Iso8608(gd_n0=gd, seed=self.seed, length=self.length, resolution=self.resolution,
                       waviness=self.waviness, band=self.band, start=self.start, taper=self.taper,
                       tracks=self.tracks, track_width=self.track_width, y_center=self.y_center,
                       iso_class=self.iso_class)


HeightTable = FlatTable | GradeTable | SineBumpsTable | Iso8608Table


# --- the file -----------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class FrictionTable:
    """``[friction]``: ``base`` mu everywhere, then ``zones`` in order (a later zone wins)."""

    base: float = _mu()
    zones: tuple[ZoneTable, ...] = param((), single=True)


@dataclass(frozen=True, kw_only=True)
class RoadTable:
    """A road file (or a scenario's inline ``road`` table)."""

    name: str | None = param(None, doc="default: the file stem")
    description: str = ""
    friction: FrictionTable
    height: tuple[HeightTable, ...] = param((), single=True)

    def validate(self, source, prefix):
        if self.name is not None and not self.name.strip():
            raise ConfigError(source, field_path(prefix, "name"), self.name, "a non-empty string")
