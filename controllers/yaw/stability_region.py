"""Seed 000 eq 32's stability region, derived from the phase portraits of the ECU's own
nonlinear two-degree-of-freedom model, fitted with two parallel lines, tabulated.

The model (eqs 33-34 without torque vectoring or rear steer; positive slip angles give
positive forces): states (beta, r), front steer delta, speed vx, road friction mu,

    m vx (dbeta/dt + r) = Fyf + Fyr,   Iz dr/dt = lf Fyf - lr Fyr,
    alpha_f = delta - beta - lf r / vx,   alpha_r = -beta + lr r / vx,

each axle's force the ECU's Magic Formula (pure lateral slip, the two wheels at their static
loads, friction mu; :mod:`controllers.common.magic_formula`).

The seed names the double-line method and says A, B1, B2 depend on (vx, delta_f, mu); it
gives no procedure. The classic construction draws the lines through the model's two saddle
points, but on seed000_ev's ECU model there are none for |beta| < 1.2 rad (the axles saturate
together, lf Fz_f ~ lr Fz_r: past the limit the car drifts rather than diverges from a saddle).
So the region is taken from the phase portrait's trajectories, as He et al. and Zhu et al. do
for cars without a clear saddle structure:

1. **Portrait.** Initial states on a grid, beta0 in +-``BETA_SPAN`` and r0 in r_eq +-
   ``YAW_SPAN_G`` mu g / vx, integrated for ``HORIZON`` s (RK4, ``STEP`` s, all at once).
2. **Classification.** A trajectory is stable when |beta| stays below ``BETA_SPIN`` and its
   end is at rest (|dbeta/dt| < ``REST_BETA_RATE``, |dr/dt| < ``REST_YAW_ACC``): it reached
   the stable node. Anything else (a spin, or still moving after the horizon) is unstable.
3. **Two lines.** Each initial state maps to the (beta, dbeta/dt) plane at t = 0. For a
   slope A, s = A beta + dbeta/dt; the node has s_n = A beta_n. B2(A) is the smallest s of an
   unstable state above s_n and B1(A) the largest below (the band holds no unstable sample).
   Over ``SLOPES`` the A that puts the most stable states inside [B1, B2] is taken; where
   several do equally well (all of them, when no unstable state lies near the origin) the
   middle one, so that A varies smoothly over the table. Samples are restricted to |beta| <= ``BETA_FIT`` (the strip is unbounded along
   its direction; far along it the model's limits, not the lines, decide).
4. A condition without an unstable sample (a car that cannot spin there) gets the band's
   edges at the portrait's extremes; without a stable node the band is closed around the
   origin (B1 = B2 - tiny: every state is outside).

The table: :func:`stability_table` on ``GRID`` (the ECU's vehicle, from its calibration).
``python scenarios/stability_region_table.py --vehicle seed000_ev --out region.npz`` builds,
prints and saves it (about 30 s on a 2-core machine); :func:`cached_table` builds it once per
calibration and keeps it in the user's cache directory.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.common.magic_formula import LoadPoint, MagicFormula, wheel_sides
from controllers.common.phase_plane import PhasePlaneBand, PhasePlaneTable
from vehsim.ecu_api import GRAVITY, Calibration

BETA_SPAN = 0.25          # rad: initial sideslip range of the portrait
YAW_SPAN_G = 1.5          # initial yaw rate range about the node, in units of mu g / vx
POINTS = 15               # initial states per axis
HORIZON = 2.5             # s
STEP = 0.02               # s, RK4 (the yaw mode's time constants are 0.05-0.2 s)
BETA_SPIN = 0.35          # rad (20 deg): past this the car has spun
REST_BETA_RATE = 0.02     # rad/s: at rest at the end of the horizon
REST_YAW_ACC = 0.05       # rad/s^2
BETA_FIT = 0.15           # rad: samples the lines are fitted to
SLOPES = np.linspace(0.25, 12.0, 48)   # 1/s: candidate A
GRID = {"vx": np.array([10.0, 15.0, 20.0, 25.0, 30.0, 35.0]),              # m/s
        "delta": np.radians([0.0, 1.0, 2.0, 3.0, 4.5, 6.0]),               # rad, front road wheel
        "mu": np.array([0.2, 0.3, 0.5, 0.8, 1.0])}


@dataclass(frozen=True, eq=False)
class LateralModel:
    """m [kg], iz [kg m^2], lf, lr [m], the ECU tyre's coefficients at the static wheel loads
    (4,) and each wheel's side of the tyre file (4,)."""

    m: float
    iz: float
    lf: float
    lr: float
    tyre: LoadPoint
    side: np.ndarray

    @classmethod
    def from_calibration(cls, cal: Calibration) -> LateralModel:
        v = cal.vehicle
        tyre = MagicFormula.from_params(cal.tyre.params, v.wheel.mu_test)
        return cls(v.mass.total, v.mass.yaw_inertia, v.mass.cg_to_front_axle, v.mass.cg_to_rear_axle,
                   tyre.at_load(np.asarray(v.static_wheel_loads, float)), wheel_sides(cal.tyre.side))

    def axle_forces(self, beta, r, delta, vx, mu):
        """(Fyf, Fyr) [N] at states (beta, r) (any matching shapes)."""
        beta, r = np.asarray(beta, float), np.asarray(r, float)
        af, ar = delta - beta - self.lf * r / vx, -beta + self.lr * r / vx
        alpha = np.stack([af, af, ar, ar], axis=-1)
        mu = np.asarray(mu, float)[..., None]                    # over the wheel axis
        fy = self.tyre.lateral(-alpha, mu, self.side)     # ISO-W: a positive force needs -alpha
        return fy[..., 0] + fy[..., 1], fy[..., 2] + fy[..., 3]

    def derivatives(self, x, delta, vx, mu):
        """d(beta, r)/dt [rad/s, rad/s^2] at x (..., 2)."""
        x = np.asarray(x, float)
        fyf, fyr = self.axle_forces(x[..., 0], x[..., 1], delta, vx, mu)
        return np.stack([(fyf + fyr) / (self.m * vx) - x[..., 1], (self.lf * fyf - self.lr * fyr) / self.iz], axis=-1)


@dataclass(frozen=True, eq=False)
class Portrait:
    """Step 1-2: the initial states (n, 2) [rad, rad/s], their dbeta/dt at t = 0 (n,), which
    were stable (n,) and the stable node (beta, r), or None without one."""

    initial: np.ndarray
    beta_rate: np.ndarray
    stable: np.ndarray
    node: tuple[float, float] | None


def portraits(model: LateralModel, vx: float, delta, mu, points: int = POINTS) -> list[Portrait]:
    """Steps 1-2 of the module docstring at speed ``vx`` [m/s] for the conditions (delta [rad],
    mu [-]) (arrays of one length C), integrated together: (C, points^2) states at once."""
    delta, mu = np.atleast_1d(np.asarray(delta, float)), np.atleast_1d(np.asarray(mu, float))
    nodes = [_node(model, vx, d, m) for d, m in zip(delta, mu)]
    centre = np.array([n[1] if n is not None else vx * d / (model.lf + model.lr) for n, d in zip(nodes, delta)])
    unit = np.linspace(-1.0, 1.0, points)
    b0, r0 = np.meshgrid(BETA_SPAN * unit, unit)
    r0 = centre[:, None] + YAW_SPAN_G * mu[:, None] * GRAVITY / vx * r0.ravel()[None, :]
    x0 = np.stack([np.broadcast_to(b0.ravel(), r0.shape), r0], axis=-1)          # (C, n, 2)
    stable = settles(model, x0, vx, delta[:, None], mu[:, None])
    rate0 = model.derivatives(x0, delta[:, None], vx, mu[:, None])[..., 0]
    return [Portrait(x0[c], rate0[c], stable[c], nodes[c]) for c in range(delta.size)]


def settles(model: LateralModel, x0: np.ndarray, vx: float, delta, mu) -> np.ndarray:
    """Step 2 for initial states ``x0`` (..., 2) [rad, rad/s] (``delta``, ``mu`` broadcast
    against x0's leading axes): True where the trajectory reaches the stable node within the
    horizon (RK4) without |beta| passing ``BETA_SPIN``."""
    f = lambda x: model.derivatives(x, delta, vx, mu)
    x, peak = np.array(x0, dtype=float), np.abs(x0[..., 0])
    for _ in range(round(HORIZON / STEP)):
        k1 = f(x)
        k2 = f(x + 0.5 * STEP * k1)
        k3 = f(x + 0.5 * STEP * k2)
        k4 = f(x + STEP * k3)
        x = x + STEP / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        x[..., 0] = np.clip(x[..., 0], -1.5, 1.5)        # a spun state stays spun, without overflow
        peak = np.maximum(peak, np.abs(x[..., 0]))
    rate = f(x)
    return (peak < BETA_SPIN) & (np.abs(rate[..., 0]) < REST_BETA_RATE) & (np.abs(rate[..., 1]) < REST_YAW_ACC)


def portrait(model: LateralModel, vx: float, delta: float, mu: float, points: int = POINTS) -> Portrait:
    """Steps 1-2 at one condition."""
    return portraits(model, vx, [delta], [mu], points)[0]


def _node(model: LateralModel, vx: float, delta: float, mu: float) -> tuple[float, float] | None:
    """The stable node: where the trajectory from straight running settles at the steer, or
    None when it spins or has not settled in 3 horizons."""
    x = np.zeros(2)
    for _ in range(round(3.0 * HORIZON / STEP)):
        x = x + STEP * model.derivatives(x, delta, vx, mu)          # Euler: only the end point matters
        if abs(x[0]) > BETA_SPIN:
            return None
    rate = model.derivatives(x, delta, vx, mu)
    if abs(rate[0]) > REST_BETA_RATE or abs(rate[1]) > REST_YAW_ACC:
        return None
    return float(x[0]), float(x[1])


def fit_band(p: Portrait) -> PhasePlaneBand:
    """Steps 3-4 of the module docstring."""
    if p.node is None:
        return PhasePlaneBand(float(np.median(SLOPES)), -1e-6, 1e-6)
    use = np.abs(p.initial[:, 0]) <= BETA_FIT
    beta, rate, stable = p.initial[use, 0], p.beta_rate[use], p.stable[use]
    counts = np.array([np.count_nonzero(stable & _inside(a, *_edges(a, beta, rate, stable, p.node[0]), beta, rate))
                       for a in SLOPES])
    # All slopes that keep the most stable states inside do equally well (with no unstable
    # state near the origin, every slope does): take the middle one, so A varies smoothly.
    a = float(np.median(SLOPES[counts == counts.max()]))
    lower, upper = _edges(a, beta, rate, stable, p.node[0])
    return PhasePlaneBand(a, float(lower), float(upper))


def _edges(a, beta, rate, stable, beta_node):
    """B1, B2 at slope ``a``: the nearest unstable s either side of the node (or the extremes)."""
    s = a * beta + rate
    s_n = a * beta_node
    bad = s[~stable]
    return np.max(bad[bad < s_n], initial=np.min(s)), np.min(bad[bad > s_n], initial=np.max(s))


def _inside(a, lower, upper, beta, rate):
    s = a * beta + rate
    return (s > lower) & (s < upper)


def band_at(model: LateralModel, vx: float, delta: float, mu: float) -> PhasePlaneBand:
    """The eq 32 band at one condition (the direct computation the table interpolates)."""
    return fit_band(portrait(model, vx, delta, mu))


def stability_table(model: LateralModel, grid: dict | None = None) -> PhasePlaneTable:
    """The (vx, delta, mu) table of the band. Negative steer mirrors positive (the model is
    symmetric: beta, r and the band change sign), so the grid's steer is |delta|; the table's
    ``delta`` grid is mirrored to cover both signs."""
    g = GRID if grid is None else grid
    dd, mm = (a.ravel() for a in np.meshgrid(g["delta"], g["mu"], indexing="ij"))
    shape = (len(g["vx"]), len(g["delta"]), len(g["mu"]))
    slope, lower, upper = np.empty(shape), np.empty(shape), np.empty(shape)
    for i, v in enumerate(g["vx"]):
        bands = [fit_band(p) for p in portraits(model, v, dd, mm)]
        slope[i] = np.reshape([b.slope for b in bands], shape[1:])
        lower[i] = np.reshape([b.lower for b in bands], shape[1:])
        upper[i] = np.reshape([b.upper for b in bands], shape[1:])
    half = PhasePlaneTable(np.asarray(g["vx"], float), np.asarray(g["delta"], float), np.asarray(g["mu"], float),
                           slope, lower, upper)
    return mirrored(half)


def mirrored(half: PhasePlaneTable) -> PhasePlaneTable:
    """A table over delta >= 0 extended to -delta: A(-d) = A(d), B1(-d) = -B2(d), B2(-d) = -B1(d)."""
    d = np.asarray(half.delta, float)
    start = 1 if d[0] == 0.0 else 0
    flip = lambda t: np.flip(np.asarray(t)[:, start:, :], axis=1)
    join = lambda neg, pos: np.concatenate([neg, np.asarray(pos)], axis=1)
    return PhasePlaneTable(half.vx, np.concatenate([-d[start:][::-1], d]), half.mu,
                           join(flip(half.slope), half.slope), join(-flip(half.upper), half.lower),
                           join(-flip(half.lower), half.upper))


def calibration_key(cal: Calibration) -> str:
    """A digest of what the table depends on: the ECU's mass, inertia, axle positions, loads,
    tyre, and this module's method constants and grid."""
    v = cal.vehicle
    parts = [v.mass.total, v.mass.yaw_inertia, v.mass.cg_to_front_axle, v.mass.cg_to_rear_axle,
             v.wheel.mu_test, *np.asarray(v.static_wheel_loads, float), cal.tyre.side,
             *sorted(cal.tyre.params.items()),
             BETA_SPAN, YAW_SPAN_G, POINTS, HORIZON, STEP, BETA_SPIN, REST_BETA_RATE, REST_YAW_ACC, BETA_FIT,
             *SLOPES, *(np.round(g, 12).tolist() for g in GRID.values())]
    return hashlib.sha1(repr(parts).encode()).hexdigest()[:16]


def cache_path(cal: Calibration) -> Path:
    """Where :func:`cached_table` keeps the calibration's table: $XDG_CACHE_HOME (or ~/.cache)
    /vehsim/stability_region/<key>.npz."""
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return root / "vehsim" / "stability_region" / f"{calibration_key(cal)}.npz"


def save_table(table: PhasePlaneTable, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
    np.savez(tmp, vx=table.vx, delta=table.delta, mu=table.mu, slope=table.slope, lower=table.lower,
             upper=table.upper)
    os.replace(tmp, path)           # atomic: a parallel run reads the old file or the new one


def load_table(path: Path) -> PhasePlaneTable:
    with np.load(path) as f:
        return PhasePlaneTable(*(f[k] for k in ("vx", "delta", "mu", "slope", "lower", "upper")))


_TABLES: dict[str, PhasePlaneTable] = {}


def cached_table(cal: Calibration) -> PhasePlaneTable:
    """:func:`stability_table` of the calibration's model: from memory, else from the disk
    cache (:func:`cache_path`), else built (about 30 s) and saved there."""
    key = calibration_key(cal)
    if key not in _TABLES:
        path = cache_path(cal)
        try:
            _TABLES[key] = load_table(path)
        except (OSError, ValueError, KeyError):
            _TABLES[key] = stability_table(LateralModel.from_calibration(cal))
            try:
                save_table(_TABLES[key], path)
            except OSError:
                pass                # a read-only home: the table lives for this process only
    return _TABLES[key]
