"""LuGre friction: the point model and the LuGre tyre (average lumped and distributed forms).

Point model (Canudas-de-Wit, Olsson, Astrom, Lischinsky 1995; seed 002 eqs 2.11-2.14, whose
extracted text is garbled and reconstructed here in the standard form):

    dz/dt = v - sigma0 |v| z / g(v)                                   (2.11)
    g(v)  = Fc + (Fs - Fc) exp(-|v / vs|^delta)                       (2.12; delta = 2 in 1995)
    F     = sigma0 z + sigma1 dz/dt + sigma2 v                        (2.13)
    sigma1(v) = sigma1 exp(-(v / vd)^2)        (optional, eq 2.14; vd <= 0 means constant sigma1)

z [m] mean bristle deflection, sigma0 [N/m], sigma1 [N s/m], sigma2 [N s/m], Fc, Fs [N], vs [m/s].

Exact-exponential update.  For v held over the step, (2.11) is linear in z:
dz/dt = v - a z with a = sigma0 |v| / g(v) >= 0, so

    z(t + dt) = z e^(-a dt) + v (1 - e^(-a dt)) / a      ((1 - e^(-a dt))/a -> dt as a -> 0)

is the exact solution: stable for any sigma0 and dt, and its fixed point is the exact steady
state z = g(v) sgn(v) / sigma0, F = g(v) sgn(v) + sigma2 v.  The force uses dz/dt at the end of
the step, dz/dt = v - a z(t + dt) (the ODE evaluated at the new state).

Tyre forms (Canudas-de-Wit & Tsiotras 1999; Canudas-de-Wit, Tsiotras, Velenis, Basset,
Gissinger 2003, "Dynamic friction models for road/tire longitudinal interaction", VSD 39(3)).
Forces per unit load (sigma0 [1/m], sigma1, sigma2 [s/m], g dimensionless), vr = slip velocity,
transport speed of the tread through the patch  c = |omega r| = |Vx + vsx|,
road condition theta (1 = the reference road; the ``mu`` argument scales like 1/theta):

    distributed:  dz/dt(zeta, t) = vr - C0 z - c dz/dzeta,  C0 = theta sigma0 |vr| / g(vr), z(0) = 0
                  F = Fz [sigma0 zbar + sigma1 d(zbar)/dt + sigma2 vr],
                  zbar = int fn(zeta) z dzeta / Fz   (load-weighted mean over the patch, length L)
    lumped:       dzbar/dt = vr - C0 zbar - kappa c zbar
                  F = Fz [sigma0 zbar + sigma1 dzbar/dt + sigma2 vr]

The damping of the distributed form acts on the local rate dz/dt(zeta, t) at a fixed point of
the patch, so it vanishes in steady state.  Deviation from the papers: their steady-state
formula carries gamma = 1 - sigma1 |vr| theta / g (damping on the bristle's rate along its
path, vr - C0 z); with their sigma1 = 4.9487 s/m that term alone gives F/Fz ~ 10 at
vr = 20 m/s, so we use the local-rate reading, for which the steady state is independent of
sigma1 (as in the lumped form).

Combined slip (vector bristle, the 2D extension of Velenis/Tsiotras/Canudas-de-Wit 2002): the
slip-velocity vector vs = (vsx, vsy) with resultant |vs| enters g(|vs|) and
C0_i = theta sigma0_i |vs| / g(|vs|) for i = x, y, so the steady resultant force is
g(|vs|)/theta (+ the viscous term): the friction limit holds along any slip direction.

Closed-form steady states (functions :func:`lumped_steady`, :func:`distributed_steady`):

    lumped:       zbar = vr / (C0 + kappa c),  F/Fz = sigma0 zbar + sigma2 vr
    distributed:  u = C0 L / c,  J = int w(zeta) exp(-C0 zeta / c) dzeta  (w = fn / Fz)
                  zbar = (vr / C0)(1 - J),  F/Fz = sigma0 zbar + sigma2 vr
                  uniform load:   J = (1 - e^(-u)) / u          (the 1999 formula
                                  F/Fz = sgn(vr)(g/theta)(1 + Z (e^(-1/Z) - 1)) + sigma2 vr,
                                  Z = 1/u, with their gamma = 1, see above)
                  parabolic load  w = 6 zeta (L - zeta) / L^3:
                                  J = 6 (u - 2 + e^(-u)(u + 2)) / u^3

Discretisation of the distributed form.  N cells of length dzeta = L/N with nodes
zeta_k = k dzeta, z_0 = 0 at the leading edge.  Semi-discrete, exponentially fitted upwind
(exact at the nodes in steady state for constant coefficients):

    dz_k/dt = vr - lam z_k + lam E z_(k-1),   x = C0 dzeta / c,  E = e^(-x),  lam = C0 / (1 - E)

(c -> 0: lam = C0, the cells decouple into point models; C0 -> 0: lam = c / dzeta, plain
upwind).  Time step: sweeping from the leading edge, each node takes the exact exponential
update with the upstream node's new value held over the step -- stable for any C0, c, dt, and
its fixed point is the exact nodal steady state.  The patch mean uses exponentially fitted
cell weights, exact for the steady profile:  cell mean = w z_(k-1) + (1 - w) z_k,
w = 1/x - 1/(e^x - 1) (1/2 for x -> 0), each cell weighted with its share of the load.
With a uniform load the simulated steady state therefore equals the closed form to rounding;
with a parabolic load the cell-wise load weighting is second order in dzeta.

Plant-facing API, sign conventions and ``out`` indices: as :mod:`vehsim.tyre.dahl`
(``vsx = omega Re - Vx``, ``vsy = -Vy``; Fx has the sign of vsx, Fy the sign of vsy;
``DYN_OUT_*``).  ``mu`` multiplies g (a friction scale on the parameter set, 1 = as given).

* :func:`lugre_lumped_step`: state float64[2] = (zbar_x, zbar_y) [m]  (``LUGRE_LUMPED_N_STATE``)
* :func:`lugre_distributed_step`: state float64[2 N] = (z_x at nodes 1..N, z_y at nodes 1..N) [m]
  (``distributed_n_state(params)``); cost grows linearly with N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehsim.jitcache import numba  # numba, with the kernel cache keyed to this source
from vehsim.config import from_mapping, load_toml, param
from vehsim.errors import ConfigError
from vehsim.paths import MODELS_DIR

from .dahl import N_DYN_OUT, write_dyn_out

_jit = numba.njit(cache=True)

SETS_FILE = MODELS_DIR / "tyres" / "lugre_sets.toml"

# ---- parameter vector layout of the LuGre tyre ----
LP_SIGMA0_X = 0
LP_SIGMA0_Y = 1
LP_SIGMA1_X = 2
LP_SIGMA1_Y = 3
LP_SIGMA2_X = 4
LP_SIGMA2_Y = 5
LP_MU_C = 6
LP_MU_S = 7
LP_V_S = 8
LP_DELTA = 9
LP_THETA = 10
LP_KAPPA = 11
LP_L = 12
LP_N = 13
LP_LOAD = 14        # 0 uniform, 1 parabolic
LP_LOAD_EXP_Y = 15  # q: sigma0_y at load Fz = sigma0_y (Fz / fz_ref)^-q
LP_FZ_REF = 16      # [N]
LUGRE_N_PARAMS = 17
LUGRE_LUMPED_N_STATE = 2
LOADS = ("uniform", "parabolic")


# --------------------------------------------------------------------------------------------
# Shared pieces
# --------------------------------------------------------------------------------------------
@_jit
def stribeck(v, fc, fs, vs, delta):
    """g(v) = Fc + (Fs - Fc) exp(-|v/vs|^delta)   (2.12)."""
    return fc + (fs - fc) * math.exp(-(abs(v / vs) ** delta))


@_jit
def _exp_update(z, v, a, dt):
    """Exact solution of dz/dt = v - a z over dt (a >= 0): returns z(t + dt)."""
    x = a * dt
    if x < 1e-12:
        return z + v * dt
    return z * math.exp(-x) - v * math.expm1(-x) / a


@_jit
def lugre_point_step(z, v, dt, sigma0, sigma1, sigma2, fc, fs, vs, delta, vd):
    """One exact-exponential step of the LuGre point model (2.11-2.14).

    z [m] deflection at t, v [m/s] velocity held over the step, dt [s]; sigma0 [N/m],
    sigma1 [N s/m], sigma2 [N s/m], fc, fs [N], vs [m/s], delta [-] Stribeck exponent,
    vd [m/s] eq 2.14 velocity (<= 0: constant sigma1).  Returns (z_new [m], F [N]).
    """
    g = stribeck(v, fc, fs, vs, delta)
    a = sigma0 * abs(v) / g                                       # (2.11): dz/dt = v - a z
    z_new = _exp_update(z, v, a, dt)
    zdot = v - a * z_new
    s1 = sigma1 * math.exp(-(v / vd) ** 2) if vd > 0.0 else sigma1   # (2.14)
    return z_new, sigma0 * z_new + s1 * zdot + sigma2 * v         # (2.13)


@_jit
def _c0(p, mu, s):
    """(C0_x, C0_y) = theta sigma0_i |vs| / (mu g(|vs|)) [1/s]."""
    g = max(mu, 1e-9) * stribeck(s, p[LP_MU_C], p[LP_MU_S], p[LP_V_S], p[LP_DELTA])
    k = p[LP_THETA] * s / g
    return k * p[LP_SIGMA0_X], k * p[LP_SIGMA0_Y]


# --------------------------------------------------------------------------------------------
# Average lumped form
# --------------------------------------------------------------------------------------------
@_jit
def _lumped_advance(p, zx, zy, mu, vx, vsx, vsy, dt):
    """New (zx, zy) and forces per unit load (fx, fy) of the lumped form for one step."""
    c = abs(vx + vsx)                                 # |omega r|
    c0x, c0y = _c0(p, mu, math.hypot(vsx, vsy))
    ax = c0x + p[LP_KAPPA] * c
    ay = c0y + p[LP_KAPPA] * c
    zx = _exp_update(zx, vsx, ax, dt)
    zy = _exp_update(zy, vsy, ay, dt)
    fx = p[LP_SIGMA0_X] * zx + p[LP_SIGMA1_X] * (vsx - ax * zx) + p[LP_SIGMA2_X] * vsx
    fy = p[LP_SIGMA0_Y] * zy + p[LP_SIGMA1_Y] * (vsy - ay * zy) + p[LP_SIGMA2_Y] * vsy
    return zx, zy, fx, fy


@_jit
def _fd_step(v):
    return 1e-7 * (1.0 + abs(v))


@_jit
def _at_load(p, fz):
    """p with the lateral stiffness of load fz [N]: sigma0_y (fz / fz_ref)^-q (q = 0: p itself).
    The MF's cornering stiffness per unit load falls with load; without this a force-per-load
    model corners the same per unit load on both axles (no load-transfer understeer)."""
    q = p[LP_LOAD_EXP_Y]
    if q == 0.0:
        return p
    pl = p.copy()
    pl[LP_SIGMA0_Y] = p[LP_SIGMA0_Y] * (fz / p[LP_FZ_REF]) ** (-q)
    return pl


@_jit
def _zero(state, out):
    for k in range(state.shape[0]):
        state[k] = 0.0
    for k in range(N_DYN_OUT):
        out[k] = 0.0


@_jit
def lugre_lumped_step(p, state, fz, mu, vx, vy, vsx, vsy, dt, out):
    """Advance the average lumped LuGre tyre by one step; write ``out`` (``DYN_OUT_*``).

    p float64[LUGRE_N_PARAMS]; state float64[2] = (zbar_x, zbar_y) [m], advanced in place;
    fz [N]; mu [-] friction scale on g; vx, vy [m/s] contact-point velocity; vsx = omega Re - Vx,
    vsy = -Vy [m/s]; dt [s].  Derivatives by central difference with the state held.
    """
    if fz <= 0.0:
        _zero(state, out)
        return
    p = _at_load(p, fz)
    zx0, zy0 = state[0], state[1]
    zx, zy, fx, fy = _lumped_advance(p, zx0, zy0, mu, vx, vsx, vsy, dt)
    h = _fd_step(vsx)
    fxp = _lumped_advance(p, zx0, zy0, mu, vx, vsx + h, vsy, dt)[2]
    fxm = _lumped_advance(p, zx0, zy0, mu, vx, vsx - h, vsy, dt)[2]
    k = _fd_step(vsy)
    fyp = _lumped_advance(p, zx0, zy0, mu, vx, vsx, vsy + k, dt)[3]
    fym = _lumped_advance(p, zx0, zy0, mu, vx, vsx, vsy - k, dt)[3]
    state[0] = zx
    state[1] = zy
    write_dyn_out(out, fz, fx, fy, fxp, fxm, h, fyp, fym, k)


@_jit
def lumped_steady(p, mu, vx, vsx, vsy):
    """Closed-form steady state of the lumped form: (Fx/Fz, Fy/Fz) [-]."""
    c = abs(vx + vsx)
    c0x, c0y = _c0(p, mu, math.hypot(vsx, vsy))
    ax = c0x + p[LP_KAPPA] * c
    ay = c0y + p[LP_KAPPA] * c
    fx = p[LP_SIGMA2_X] * vsx
    fy = p[LP_SIGMA2_Y] * vsy
    if ax > 0.0:
        fx += p[LP_SIGMA0_X] * vsx / ax
    if ay > 0.0:
        fy += p[LP_SIGMA0_Y] * vsy / ay
    return fx, fy


# --------------------------------------------------------------------------------------------
# Distributed form
# --------------------------------------------------------------------------------------------
@_jit
def _load_share(load, k, n):
    """Share of the load carried by cell k (0-based) of n: uniform or parabolic 6s(1-s)."""
    if load == 0.0:
        return 1.0 / n
    s0 = k / n
    s1 = (k + 1) / n
    return (3.0 * s1 * s1 - 2.0 * s1 ** 3) - (3.0 * s0 * s0 - 2.0 * s0 ** 3)


@_jit
def _fitted(c0, c, dz):
    """Fitted coefficients of one cell: (lam, lamE, w) for x = c0 dz / c (see module doc)."""
    if c <= 0.0:
        return c0, 0.0, 0.0                            # no transport: local point models
    r = c / dz
    x = c0 / r
    if x < 1e-6:
        return r * (1.0 + 0.5 * x), r * (1.0 - 0.5 * x), 0.5 - x / 12.0
    if x > 700.0:
        return c0, 0.0, 1.0 / x
    em1 = math.expm1(x)                                # e^x - 1
    lam = c0 * (em1 + 1.0) / em1                       # C0 / (1 - e^-x)
    return lam, c0 / em1, 1.0 / x - 1.0 / em1          # lam E = C0 / (e^x - 1)


@_jit
def _distributed_sweep(p, state, off, n, v, c0, c, dt, load, commit):
    """Advance one direction's nodes (state[off:off+n]).

    Returns (zbar, zbar_dot): the load-weighted mean deflection and the mean of dz/dt at the
    nodes (the semi-discrete right-hand side at the new state).
    """
    dz = p[LP_L] / n
    lam, lam_e, w = _fitted(c0, c, dz)
    zprev = 0.0                                        # z at the leading edge
    rprev = 0.0
    zbar = 0.0
    rbar = 0.0
    for k in range(n):
        znew = _exp_update(state[off + k], v + lam_e * zprev, lam, dt)
        rate = v + lam_e * zprev - lam * znew
        share = _load_share(load, k, n)
        zbar += share * (w * zprev + (1.0 - w) * znew)
        rbar += share * (w * rprev + (1.0 - w) * rate)
        if commit:
            state[off + k] = znew
        zprev = znew
        rprev = rate
    return zbar, rbar


@_jit
def _distributed_force(p, state, mu, vx, vsx, vsy, dt, commit):
    n = int(p[LP_N])
    load = p[LP_LOAD]
    c = abs(vx + vsx)
    c0x, c0y = _c0(p, mu, math.hypot(vsx, vsy))
    zx, rx = _distributed_sweep(p, state, 0, n, vsx, c0x, c, dt, load, commit)
    zy, ry = _distributed_sweep(p, state, n, n, vsy, c0y, c, dt, load, commit)
    fx = p[LP_SIGMA0_X] * zx + p[LP_SIGMA1_X] * rx + p[LP_SIGMA2_X] * vsx
    fy = p[LP_SIGMA0_Y] * zy + p[LP_SIGMA1_Y] * ry + p[LP_SIGMA2_Y] * vsy
    return fx, fy


@_jit
def lugre_distributed_step(p, state, fz, mu, vx, vy, vsx, vsy, dt, out):
    """Advance the distributed LuGre tyre by one step; write ``out`` (``DYN_OUT_*``).

    state float64[2N]: z_x at nodes 1..N then z_y at nodes 1..N [m] (node N = trailing edge).
    Other arguments and conventions as :func:`lugre_lumped_step`.  Cost ~ 5 sweeps of N nodes
    per direction (the derivatives are central differences of the sweep, state held).
    """
    if fz <= 0.0:
        _zero(state, out)
        return
    p = _at_load(p, fz)
    h = _fd_step(vsx)
    fxp = _distributed_force(p, state, mu, vx, vsx + h, vsy, dt, False)[0]
    fxm = _distributed_force(p, state, mu, vx, vsx - h, vsy, dt, False)[0]
    k = _fd_step(vsy)
    fyp = _distributed_force(p, state, mu, vx, vsx, vsy + k, dt, False)[1]
    fym = _distributed_force(p, state, mu, vx, vsx, vsy - k, dt, False)[1]
    fx, fy = _distributed_force(p, state, mu, vx, vsx, vsy, dt, True)
    write_dyn_out(out, fz, fx, fy, fxp, fxm, h, fyp, fym, k)


@_jit
def _patch_integral(u, load):
    """J = int w(zeta) exp(-u zeta/L) dzeta for the uniform or parabolic load (module doc)."""
    if load == 0.0:
        if u < 1e-8:
            return 1.0 - 0.5 * u
        return -math.expm1(-u) / u
    if u < 0.05:
        return 1.0 - u / 2.0 + 3.0 * u * u / 20.0 - u ** 3 / 30.0 + u ** 4 / 168.0
    return 6.0 * (u - 2.0 + math.exp(-u) * (u + 2.0)) / u ** 3


@_jit
def _distributed_steady_1d(sigma0, sigma2, v, c0, c, length, load):
    if c0 <= 0.0:
        return sigma2 * v
    if c <= 0.0:
        return sigma0 * v / c0 + sigma2 * v            # locked wheel: every bristle saturated
    j = _patch_integral(c0 * length / c, load)
    return sigma0 * (v / c0) * (1.0 - j) + sigma2 * v


@_jit
def distributed_steady(p, mu, vx, vsx, vsy):
    """Closed-form steady state of the distributed form: (Fx/Fz, Fy/Fz) [-]."""
    c = abs(vx + vsx)
    c0x, c0y = _c0(p, mu, math.hypot(vsx, vsy))
    fx = _distributed_steady_1d(p[LP_SIGMA0_X], p[LP_SIGMA2_X], vsx, c0x, c,
                                p[LP_L], p[LP_LOAD])
    fy = _distributed_steady_1d(p[LP_SIGMA0_Y], p[LP_SIGMA2_Y], vsy, c0y, c,
                                p[LP_L], p[LP_LOAD])
    return fx, fy


def steady_curve(params: "LuGreTyreParams", form: str, slip, vx: float = 20.0, direction: str = "x",
                 mu: float = 1.0) -> np.ndarray:
    """Closed-form steady force per unit load vs slip (numpy helper for plots and tests).

    form "lumped" or "distributed"; direction "x": slip ratio kappa, vsx = kappa vx;
    "y": lateral slip tan(alpha), vsy = -vx tan(alpha) (so Fy < 0 for alpha > 0).
    """
    p = params.vector()
    fn = lumped_steady if form == "lumped" else distributed_steady
    out = []
    for s in np.atleast_1d(np.asarray(slip, dtype=float)):
        if direction == "x":
            out.append(fn(p, mu, vx, s * vx, 0.0)[0])
        else:
            out.append(fn(p, mu, vx, 0.0, -s * vx)[1])
    return np.array(out)


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LuGreTyreParams:
    """One LuGre tyre/road parameter set (forces per unit load; SI units)."""

    sigma0_x: float = param(unit="1/m", lo=0.0, lo_open=True, doc="bristle stiffness, longitudinal")
    sigma0_y: float = param(unit="1/m", lo=0.0, lo_open=True, doc="bristle stiffness, lateral")
    sigma1_x: float = param(unit="s/m", lo=0.0, doc="bristle damping, longitudinal")
    sigma1_y: float = param(unit="s/m", lo=0.0, doc="bristle damping, lateral")
    sigma2_x: float = param(unit="s/m", lo=0.0, hi=1.0, doc="viscous friction, longitudinal")
    sigma2_y: float = param(unit="s/m", lo=0.0, hi=1.0, doc="viscous friction, lateral")
    mu_c: float = param(unit="-", lo=0.0, lo_open=True, hi=3.0, doc="Coulomb friction")
    mu_s: float = param(unit="-", lo=0.0, lo_open=True, hi=3.0, doc="static friction")
    v_s: float = param(unit="m/s", lo=0.0, lo_open=True, doc="Stribeck velocity")
    kappa: float = param(unit="1/m", lo=0.0, doc="load-distribution constant of the lumped form")
    patch_length: float = param(unit="m", lo=0.0, lo_open=True, hi=1.0, doc="contact patch length L")
    delta: float = param(0.5, unit="-", lo=0.0, lo_open=True, hi=4.0, doc="Stribeck exponent")
    theta: float = param(1.0, unit="-", lo=0.0, lo_open=True, doc="road condition (g -> g/theta)")
    n_cells: int = param(20, unit="-", lo=1, hi=1000, doc="cells of the distributed form")
    load: str = param("uniform", choices=LOADS, doc="normal load distribution along the patch")
    load_exponent_y: float = param(0.0, unit="-", lo=-1.0, hi=1.0,
                                   doc="q: sigma0_y at load Fz is sigma0_y (Fz / fz_ref)^-q")
    fz_ref: float = param(4000.0, unit="N", lo=0.0, lo_open=True, doc="load at which sigma0_y holds")
    source: str = param("", doc="where the numbers come from")

    def validate(self, source=None, prefix: str = "") -> None:
        if self.mu_s < self.mu_c:
            where = f"{prefix}.mu_s" if prefix else "mu_s"
            raise ConfigError(source, where, self.mu_s, f">= mu_c = {self.mu_c}")

    def vector(self) -> np.ndarray:
        """float64[LUGRE_N_PARAMS] for the njit kernels."""
        return np.array([self.sigma0_x, self.sigma0_y, self.sigma1_x, self.sigma1_y, self.sigma2_x,
                         self.sigma2_y, self.mu_c, self.mu_s, self.v_s, self.delta, self.theta,
                         self.kappa, self.patch_length, float(self.n_cells),
                         float(LOADS.index(self.load)), self.load_exponent_y, self.fz_ref],
                        dtype=np.float64)

    @property
    def distributed_n_state(self) -> int:
        """Length of the distributed form's state vector (2 N)."""
        return 2 * self.n_cells


def load_lugre_sets(path: str | Path = SETS_FILE) -> dict[str, LuGreTyreParams]:
    """All parameter sets of a LuGre sets file ({name: LuGreTyreParams}), validated."""
    path = Path(path)
    data = load_toml(path)
    if not data:
        raise ConfigError(path, "<file>", None, "at least one [set] table")
    sets = {}
    for name, table in data.items():
        if not isinstance(table, dict):
            raise ConfigError(path, name, table, "a table of LuGre parameters")
        sets[name] = from_mapping(LuGreTyreParams, table, path, name)
    return sets


def load_lugre_set(name: str, path: str | Path = SETS_FILE) -> LuGreTyreParams:
    """One named set (e.g. "dry_asphalt", "wet_asphalt", "snow")."""
    sets = load_lugre_sets(path)
    if name not in sets:
        raise ConfigError(path, "<set>", name, f"one of {', '.join(sets)}")
    return sets[name]
