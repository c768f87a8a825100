"""The :class:`Road`: friction zones and height components with the numpy queries, read from
a road file or an inline table; :func:`load_road`, :func:`bundled_roads`."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from vehsim.config import from_mapping, load_toml
from vehsim.errors import ConfigError
from vehsim.paths import MODELS_DIR, is_file

from .geometry import tile
from .kernel import _query_many, pack
from .primitives import FrictionZone, HeightComponent
from .schema import RoadTable


@dataclass(frozen=True)
class Road:
    """A road: ``base_mu`` [-] everywhere, friction ``zones`` (later wins) and the sum of
    ``heights`` components (empty: flat at z = 0).  ``source`` is the file it came from."""

    name: str
    source: str | None
    base_mu: float
    zones: tuple[FrictionZone, ...] = ()
    heights: tuple[HeightComponent, ...] = ()
    description: str = ""

    @classmethod
    def from_config(cls, cfg: Mapping, source: str | Path | None = None, *, field_prefix: str = "") -> Road:
        """Parse and validate a road table (schema: :mod:`vehsim.road.schema`, README).

        ``source`` names the file in error messages; ``field_prefix`` (e.g. ``"road"`` for a
        table inline in a scenario) is prepended to field paths.  Raises ConfigError.
        """
        src = str(source) if source is not None else None
        if not isinstance(cfg, Mapping):
            raise ConfigError(src, field_prefix or "<road>", cfg, "must be a table")
        t = from_mapping(RoadTable, cfg, src, field_prefix)
        default_name = Path(src).stem if src and not field_prefix else "inline"
        heights = tuple(c for c in (h.build() for h in t.height) if c is not None)  # flat: nothing
        return cls(default_name if t.name is None else t.name, src, t.friction.base,
                   tuple(z.build() for z in t.friction.zones), heights, t.description)

    # -- kernel arrays --
    @cached_property
    def kernel_args(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(friction (R, 8), height (1 + 10 n,), profile (T, N)) float64, read-only; see
        the layout comment in :mod:`vehsim.road.kernel`."""
        return pack(self.base_mu, self.zones, self.heights)

    # -- numpy conveniences (all through the kernel) --
    def query(self, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(z [m], dz/dx, dz/dy, mu) at broadcast arrays x, y [m]."""
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        out = np.empty((4, xb.size))
        _query_many(*self.kernel_args, np.ascontiguousarray(xb).ravel(), np.ascontiguousarray(yb).ravel(), out)
        return tuple(o.reshape(xb.shape) for o in out)  # type: ignore[return-value]

    def mu(self, x, y) -> np.ndarray:
        """Friction coefficient [-] at x, y [m] (arrays broadcast)."""
        return self.query(x, y)[3]

    def height(self, x, y) -> np.ndarray:
        """Surface height z [m] at x, y [m] (arrays broadcast)."""
        return self.query(x, y)[0]

    def slope(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """(dz/dx, dz/dy) [-] at x, y [m] (arrays broadcast)."""
        q = self.query(x, y)
        return q[1], q[2]

    def display_patches(self, extent: tuple[float, float, float, float]) -> list[tuple[np.ndarray, float]]:
        """Convex CCW polygons (N, 2) [m] with their mu that tile ``extent`` =
        (x_min, x_max, y_min, y_max) [m] exactly, for colouring the ground in a viewer."""
        x0, x1, y0, y1 = (float(e) for e in extent)
        if not (x0 < x1 and y0 < y1) or not all(map(math.isfinite, (x0, x1, y0, y1))):
            raise ConfigError(self.source, "extent", extent, "finite (x_min, x_max, y_min, y_max) with min < max")
        return tile(self.base_mu, self.zones, (x0, x1, y0, y1))

    def describe(self) -> str:
        """One line: name, friction primitives, height components."""
        parts = [f"base mu {self.base_mu:g}"] + [z.describe() for z in self.zones]
        h = "; ".join(c.describe() for c in self.heights) or "flat"
        text = f"{self.name}: " + "; ".join(parts) + f"; height: {h}"
        return f"{text} ({self.description})" if self.description else text


# --- files ------------------------------------------------------------------------
def _roads_dir() -> Path:
    """Where bundled road files live (models/roads of a checkout or of the installed package)."""
    return MODELS_DIR / "roads"


def bundled_roads() -> list[str]:
    """Names of the road files shipped in models/roads."""
    return sorted(p.stem for p in _roads_dir().glob("*.toml"))


def load_road(name_or_path: str | Path, referrer: str | Path | None = None) -> Road:
    """Load a road by bundled name (``"ice"`` -> models/roads/ice.toml) or by file path;
    ``referrer`` is the file that names the road (a scenario), for the message when there
    is no such road."""
    s = str(name_or_path)
    is_path = isinstance(name_or_path, Path) or s.endswith(".toml") or "/" in s or "\\" in s
    path = Path(s) if is_path else _roads_dir() / f"{s}.toml"
    if not is_file(path):
        raise ConfigError(referrer if referrer is not None else path, "road", s,
                          "road file not found; a path, or one of: " + ", ".join(bundled_roads()))
    return Road.from_config(load_toml(path), path)
