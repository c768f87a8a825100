"""Seed 000 eq 32: the beta-betadot phase-plane stability region (double-line method).

B1 <= A beta + beta_dot <= B2, with A [1/s], B1, B2 [rad/s] constant (:class:`PhasePlaneBand`)
or tabulated over (vx, delta_f, mu) and interpolated (:class:`PhasePlaneTable`), as a yaw
controller looks them up online and the metrics measure the excursion. Pure data and numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.common.grid import cell


@dataclass(frozen=True)
class PhasePlaneBand:
    """Seed 000 eq 32, the double-linear boundary B1 <= A beta + beta_dot <= B2.

    ``slope`` A [1/s], ``lower`` B1 and ``upper`` B2 [rad/s]. The seed makes A, B1, B2 functions
    of vx, delta_f and mu (see ``PhasePlaneTable``); it gives no numbers, so there is no default.
    """
    slope: float
    lower: float
    upper: float

    def __post_init__(self):
        if not self.lower < self.upper:
            raise ValueError(f"phase-plane band needs lower < upper; got B1={self.lower}, "
                             f"B2={self.upper}")

    def excess(self, beta, beta_dot):
        """How far A beta + beta_dot lies outside [B1, B2] [rad/s] (0 inside)."""
        return band_excess(self.slope, self.lower, self.upper, beta, beta_dot)

    def contains(self, beta, beta_dot):
        return self.excess(beta, beta_dot) <= 0.0


def band_excess(a, b1, b2, beta, beta_dot):
    """How far A beta + beta_dot lies outside [B1, B2] [rad/s] (0 inside); A, B1, B2 scalars or per sample."""
    s = np.asarray(a) * np.asarray(beta, dtype=float) + np.asarray(beta_dot, dtype=float)
    return np.maximum(np.maximum(s - b2, b1 - s), 0.0)


@dataclass(frozen=True, eq=False)
class PhasePlaneTable:
    """Seed 000 section 4.1: A, B1, B2 pre-computed on a (vx, delta_f, mu) grid, interpolated.

    ``vx`` [m/s], ``delta`` [rad], ``mu`` [-] are ascending 1-D grids; ``slope``, ``lower``,
    ``upper`` are arrays of shape (len(vx), len(delta), len(mu)). Lookup is trilinear, with the
    query clamped to the grid (no extrapolation).
    """
    vx: np.ndarray
    delta: np.ndarray
    mu: np.ndarray
    slope: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self):
        shape = (len(self.vx), len(self.delta), len(self.mu))
        for name in ("vx", "delta", "mu"):
            g = np.asarray(getattr(self, name), dtype=float)
            if g.ndim != 1 or g.size < 1 or np.any(np.diff(g) <= 0):
                raise ValueError(f"phase-plane table grid '{name}' must be 1-D and ascending")
        for name in ("slope", "lower", "upper"):
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"phase-plane table '{name}' has shape "
                                 f"{np.shape(getattr(self, name))}, expected {shape}")

    @classmethod
    def from_function(cls, vx, delta, mu, band_of) -> PhasePlaneTable:
        """Tabulate ``band_of(vx, delta, mu) -> PhasePlaneBand`` on the grid."""
        bands = [[[band_of(v, d, m) for m in mu] for d in delta] for v in vx]
        pick = lambda f: np.array([[[f(b) for b in row] for row in plane] for plane in bands])
        return cls(np.asarray(vx, float), np.asarray(delta, float), np.asarray(mu, float),
                   pick(lambda b: b.slope), pick(lambda b: b.lower), pick(lambda b: b.upper))

    def lookup(self, vx, delta, mu) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B1, B2) at the query points (arrays broadcast together)."""
        q = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (vx, delta, mu)))
        idx, wts = [], []
        for grid, v in zip((self.vx, self.delta, self.mu), q):
            g = np.asarray(grid, dtype=float)
            if g.size == 1:
                idx.append((np.zeros(v.shape, int), np.zeros(v.shape, int)))
                wts.append(np.zeros(v.shape))
                continue
            vc = np.clip(v, g[0], g[-1])
            i = np.clip(np.searchsorted(g, vc, side="right") - 1, 0, g.size - 2)
            idx.append((i, i + 1))
            wts.append((vc - g[i]) / (g[i + 1] - g[i]))
        out = []
        for table in (self.slope, self.lower, self.upper):
            tab = np.asarray(table, dtype=float)
            acc = np.zeros(q[0].shape)
            for corner in range(8):
                bits = [(corner >> k) & 1 for k in range(3)]
                w = np.ones(q[0].shape)
                ii = []
                for k, bit in enumerate(bits):
                    w = w * (wts[k] if bit else 1.0 - wts[k])
                    ii.append(idx[k][bit])
                acc = acc + w * tab[ii[0], ii[1], ii[2]]
            out.append(acc)
        return out[0], out[1], out[2]

    def excess(self, beta, beta_dot, vx, delta, mu):
        a, b1, b2 = self.lookup(vx, delta, mu)
        return band_excess(a, b1, b2, beta, beta_dot)

    def band(self, vx: float, delta: float, mu: float) -> tuple[float, float, float]:
        """(A, B1, B2) at one point, as :meth:`lookup` gives it, in a few microseconds (the
        controller's online lookup: scalars, no temporary arrays)."""
        stacked = self.__dict__.get("_stacked")
        if stacked is None:     # (nx, nd, nm, 3), built on the first call (frozen dataclass)
            stacked = np.stack([np.asarray(t, float) for t in (self.slope, self.lower, self.upper)], axis=-1)
            object.__setattr__(self, "_stacked", stacked)
            object.__setattr__(self, "_grids", tuple(list(map(float, g)) for g in (self.vx, self.delta, self.mu)))
        cells = [cell(g, float(v)) for g, v in zip(self._grids, (vx, delta, mu))]
        (i0, i1, wi), (j0, j1, wj), (k0, k1, wk) = cells
        lo = stacked[i0, j0, k0] * (1 - wk) + stacked[i0, j0, k1] * wk
        lo2 = stacked[i0, j1, k0] * (1 - wk) + stacked[i0, j1, k1] * wk
        hi = stacked[i1, j0, k0] * (1 - wk) + stacked[i1, j0, k1] * wk
        hi2 = stacked[i1, j1, k0] * (1 - wk) + stacked[i1, j1, k1] * wk
        out = (lo * (1 - wj) + lo2 * wj) * (1 - wi) + (hi * (1 - wj) + hi2 * wj) * wi
        return float(out[0]), float(out[1]), float(out[2])

    def contains(self, beta, beta_dot, vx, delta, mu):
        return self.excess(beta, beta_dot, vx, delta, mu) <= 0.0

