"""Road primitives in SI units and rad: friction zones and height components.

These are what the kernel arrays are packed from (:func:`vehsim.road.kernel.pack`) and what
``describe()`` reports; :mod:`vehsim.road.schema` reads them from TOML.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .iso8608 import iso8608_profile


@dataclass(frozen=True)
class SplitZone:
    """Split mu about the directed line through ``point`` [m] with ``heading`` [rad].

    ``left`` applies where the point lies strictly left of the line (heading 0: y > y0),
    ``right`` elsewhere, including on the line.  Covers the whole plane.
    """

    point: tuple[float, float]
    heading: float
    left: float
    right: float

    def describe(self) -> str:
        return (
            f"split line through ({self.point[0]:g}, {self.point[1]:g}) m heading "
            f"{math.degrees(self.heading):g} deg: left {self.left:g}, right {self.right:g}"
        )


@dataclass(frozen=True)
class StepZone:
    """mu for x0 <= x < x1 [m] (x1 = inf: to the end), any y."""

    x0: float
    x1: float
    mu: float

    def describe(self) -> str:
        end = "" if math.isinf(self.x1) else f" until x = {self.x1:g} m"
        return f"step to {self.mu:g} at x = {self.x0:g} m{end}"


@dataclass(frozen=True)
class RectZone:
    """mu in the axis-aligned box x0 <= x < x1, y0 <= y < y1 [m] (bounds may be infinite)."""

    x0: float
    x1: float
    y0: float
    y1: float
    mu: float

    def describe(self) -> str:
        return f"rect x [{self.x0:g}, {self.x1:g}) y [{self.y0:g}, {self.y1:g}) m: {self.mu:g}"


@dataclass(frozen=True)
class PolygonZone:
    """mu inside a simple (non-self-intersecting) polygon, vertices [m] in either order."""

    vertices: tuple[tuple[float, float], ...]
    mu: float

    def describe(self) -> str:
        return f"polygon of {len(self.vertices)} vertices: {self.mu:g}"


@dataclass(frozen=True)
class Grade:
    """Constant grade dz/ds = ``grade`` [-] along ``heading`` [rad] (8 % -> 0.08).

    s = (p - point) . (cos h, sin h) [m].  Everywhere if ``start`` is None (z = 0 at
    ``point``); otherwise flat for s <= start, a parabolic vertical curve of length
    ``transition`` [m] (continuous slope), then the grade.
    """

    grade: float
    heading: float = 0.0
    point: tuple[float, float] = (0.0, 0.0)
    start: float | None = None
    transition: float = 0.0

    def describe(self) -> str:
        where = "everywhere" if self.start is None else f"from s = {self.start:g} m"
        return f"grade {100 * self.grade:g} % heading {math.degrees(self.heading):g} deg {where}"


@dataclass(frozen=True)
class SineBumps:
    """Bump train z = A (1 - cos(2 pi (x - x_start) / wavelength)) for x_start < x < x_end.

    ``amplitude`` A [m] (peak height 2 A, z and slope zero at both ends), ``wavelength`` [m];
    ``x_end`` [m] is already snapped to a whole number of wavelengths.  ``side`` "both",
    "left" (y > y_center) or "right"; one-sided bumps fade in over ``edge`` [m] about
    y_center with a smoothstep so z stays C1 in y.
    """

    amplitude: float
    wavelength: float
    x_start: float
    x_end: float
    side: str = "both"
    y_center: float = 0.0
    edge: float = 0.1

    @property
    def count(self) -> int:
        return int(round((self.x_end - self.x_start) / self.wavelength))

    def describe(self) -> str:
        return (
            f"{self.count} sine bumps amplitude {self.amplitude:g} m wavelength "
            f"{self.wavelength:g} m from x = {self.x_start:g} m, {self.side}"
        )


@dataclass(frozen=True)
class Iso8608:
    """Seeded ISO 8608 random profile along x from ``start`` for ``length`` [m].

    ``gd_n0`` [m^3] at n0 = 0.1 cycles/m, ``waviness`` w [-], ``band`` [cycles/m],
    ``resolution`` sample spacing [m], ``taper`` [m] raised-cosine ramp at each end,
    ``tracks`` "independent" or "identical", wheel tracks at y_center +/- track_width/2 [m].
    ``iso_class`` is the class letter when the file gave one (for describe()).
    """

    gd_n0: float
    seed: int
    length: float
    resolution: float = 0.02
    waviness: float = 2.0
    band: tuple[float, float] = (0.01, 10.0)
    start: float = 0.0
    taper: float = 5.0
    tracks: str = "independent"
    track_width: float = 1.6
    y_center: float = 0.0
    iso_class: str | None = None

    def samples(self) -> np.ndarray:
        """The sampled track(s), shape (1 or 2, N) [m]: row 0 right track, row 1 left."""
        return iso8608_profile(
            self.gd_n0, self.waviness, self.band, self.length, self.resolution, self.seed,
            self.taper, 1 if self.tracks == "identical" else 2,
        )

    def describe(self) -> str:
        level = f"class {self.iso_class}" if self.iso_class else f"Gd(n0) {self.gd_n0:g} m^3"
        return (
            f"ISO 8608 {level} (w {self.waviness:g}) seed {self.seed}, {self.length:g} m at "
            f"{self.resolution:g} m, band {self.band[0]:g}-{self.band[1]:g} cycles/m, "
            f"{self.tracks} tracks"
        )


FrictionZone = SplitZone | StepZone | RectZone | PolygonZone
HeightComponent = Grade | SineBumps | Iso8608
