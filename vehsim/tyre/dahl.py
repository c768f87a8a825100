"""Dahl friction: the point element of the validation rig and a Dahl tyre.

Source: seed 002, section 2.2.2 (eqs 2.6-2.10) and section 3.1 (eqs 3.1-3.9); P. R. Dahl (1968,
1977).  The PDF extraction of the seed garbles the equations; they are reconstructed here in
their standard form (Dahl 1977; Olsson et al. 1998):

    dF/dx = sigma0 |1 - (F/Fc) sgn(v)|^i  S                          (2.6)
    S     = sgn(1 - (F/Fc) sgn(v))                                    (2.7)
    dF/dt = dF/dx dx/dt = sigma0 |1 - (F/Fc) sgn(v)|^i S v            (2.8)
    i = 1:   dF/dt = sigma0 (v - F |v| / Fc)                           (2.9)
    steady state: F = Fc sgn(v)                                       (2.10)

sigma0 [N/m] rest stiffness, Fc [N] Coulomb force, i [-] exponent, v [m/s] sliding velocity.

State update (stable at any step and any stiffness)
---------------------------------------------------
Write F_ss = Fc sgn(v) and w = |F_ss - F| / Fc (w = |1 - (F/Fc) sgn v|, in [0, 2] for |F| <= Fc).
For v constant over the step, (2.8) becomes  dF/dt = c w^(i-1) (F_ss - F),  c = sigma0 |v| / Fc:
F moves on the straight line towards F_ss and  dw/dt = -c w^i,  which integrates exactly:

    i = 1:   w(t + dt) = w e^(-c dt)                                  (exact exponential)
    i > 1:   w(t + dt) = (w^(1-i) + (i-1) c dt)^(1/(1-i))
    i < 1:   w(t + dt) = max(0, w^(1-i) - (1-i) c dt)^(1/(1-i))       (reaches 0 in finite time)

    F(t + dt) = F_ss + (F - F_ss) w(t + dt) / w.

The update is the exact solution for a velocity held over the step, so it is stable and exact
for any sigma0 and dt; with |F| <= Fc it never leaves [-Fc, Fc] (F(t+dt) lies between F and F_ss).
v = 0 leaves F unchanged (the bond holds).

Tyre form
---------
The vector form of the same law, F = (Fx, Fy), v = slip-velocity vector, |v| its resultant,
F_ss = Fc v/|v|, is applied to the force per unit load  f = F / Fz  with Fc = mu (road friction
coefficient): the resultant never exceeds mu Fz, and a change of Fz scales the force with it.
Longitudinal and lateral stiffnesses may differ for i = 1 (each component relaxes exactly
at its own rate towards its F_ss component); for i != 1 they must be equal (the update above
is then exact).  The damping term of eq 3.9 (sigma1 v, there in the mass equation) is
available as a viscous force per unit load  sigma1_x vsx, sigma1_y vsy.

Plant-facing API and conventions (shared with lugre.py and transient.py)
-------------------------------------------------------------------------
``dahl_tyre_step(p, state, fz, mu, vx, vy, vsx, vsy, dt, out)`` advances ``state`` by one
step and writes ``out`` at the ``DYN_OUT_*`` indices:

* ``vsx = omega Re - Vx`` [m/s]: longitudinal slip velocity (ISO/TYDEX), positive when driving;
* ``vsy = -Vy`` [m/s]: minus the lateral velocity of the contact point along +y (ISO-W); the
  force opposes the sliding of the tread, so Fx has the sign of vsx and Fy the sign of vsy
  (positive slip angle alpha = atan(Vy/|Vx|) gives negative Fy, as the Magic Formula);
* Fx forward, Fy to the left [N]; Mz = 0;
* ``DYN_OUT_DFX_DVSX`` = dFx/dvsx [N s/m] of this step's output (state at the start of the step
  held, inputs held over the step; central difference of the exact update), which the plant
  uses to integrate the wheel spin implicitly; ``DYN_OUT_DFY_DVSY`` likewise.
* State layout: ``state[0] = Fx/Fz``, ``state[1] = Fy/Fz`` [-] (``DAHL_N_STATE = 2``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehsim.jitcache import numba  # numba, with the kernel cache keyed to this source
from vehsim.config import param
from vehsim.errors import ConfigError

_jit = numba.njit(cache=True)

# ---- output layout of every dynamic tyre kernel (dahl, lugre, mf transient) ----
DYN_OUT_FX = 0        # longitudinal force [N]
DYN_OUT_FY = 1        # lateral force [N]
DYN_OUT_MZ = 2        # aligning moment [N m] (0 for the friction models)
DYN_OUT_DFX_DVSX = 3  # dFx/dvsx of this step's output [N s/m]
DYN_OUT_DFY_DVSY = 4  # dFy/dvsy of this step's output [N s/m]
N_DYN_OUT = 5

DAHL_N_STATE = 2

# ---- parameter vector of the Dahl tyre ----
DP_SIGMA0_X = 0   # [1/m] stiffness per unit load, longitudinal
DP_SIGMA0_Y = 1   # [1/m] lateral
DP_EXPONENT = 2   # i [-]
DP_SIGMA1_X = 3   # [s/m] viscous term of eq 3.9 per unit load, longitudinal
DP_SIGMA1_Y = 4   # [s/m] lateral
DAHL_N_PARAMS = 5


@_jit
def write_dyn_out(out, fz, fx, fy, fxp, fxm, h, fyp, fym, k):
    """Fill ``out`` (DYN_OUT_*) from forces per unit load and their central differences
    (fxp - fxm over 2h in vsx, fyp - fym over 2k in vsy); the friction models have no Mz."""
    out[DYN_OUT_FX] = fz * fx
    out[DYN_OUT_FY] = fz * fy
    out[DYN_OUT_MZ] = 0.0
    out[DYN_OUT_DFX_DVSX] = fz * (fxp - fxm) / (2.0 * h)
    out[DYN_OUT_DFY_DVSY] = fz * (fyp - fym) / (2.0 * k)


@_jit
def _fd_step(v):
    """Central-difference step [m/s] for d(force)/d(slip velocity)."""
    return 1e-7 * (1.0 + abs(v))


@_jit
def dahl_vector_update(fx, fy, vx, vy, dt, sigma0_x, sigma0_y, fc, exponent):
    """Exact update of the vector Dahl law (2.8) over dt for a constant velocity (vx, vy).

    Units: forces in the unit of ``fc`` (N, or per unit load), sigma0 [fc-unit/m], v [m/s],
    dt [s].  Returns (fx_new, fy_new).  See the module docstring for the derivation.
    """
    s = math.hypot(vx, vy)
    if s == 0.0 or dt <= 0.0:
        return fx, fy                                   # v = 0: the bond holds (dF/dt = 0)
    if fc <= 0.0:
        return 0.0, 0.0
    ssx = fc * vx / s                                   # F_ss = Fc v/|v|          (2.10)
    ssy = fc * vy / s
    if exponent == 1.0:
        # (2.9): each component relaxes exponentially towards F_ss at sigma0 |v| / Fc.
        gx = -math.expm1(-sigma0_x * s / fc * dt)       # 1 - e^(-c dt), accurate for small c dt
        gy = -math.expm1(-sigma0_y * s / fc * dt)
        return fx + (ssx - fx) * gx, fy + (ssy - fy) * gy
    w = math.hypot(ssx - fx, ssy - fy) / fc
    if w == 0.0:
        return fx, fy
    cdt = sigma0_x * s / fc * dt
    a = 1.0 - exponent
    if exponent > 1.0:
        w_new = (w ** a - a * cdt) ** (1.0 / a)         # a < 0: algebraic decay
    else:
        base = w ** a - a * cdt
        w_new = base ** (1.0 / a) if base > 0.0 else 0.0
    r = w_new / w
    return ssx + (fx - ssx) * r, ssy + (fy - ssy) * r


@_jit
def dahl_step(F, v, dt, sigma0, fc, exponent=1.0):
    """One step of the Dahl friction element (2.8): returns F(t + dt) [N].

    F [N] friction force at t, v [m/s] velocity held over the step, dt [s], sigma0 [N/m],
    fc [N], exponent i [-].  Exact for constant v, any i > 0, any stiffness (module docstring).
    """
    return dahl_vector_update(F, 0.0, v, 0.0, dt, sigma0, sigma0, fc, exponent)[0]


def dahl_analytic(x: np.ndarray, sigma0: float, fc: float, f0: float = 0.0) -> np.ndarray:
    """Analytic Dahl force (i = 1) along a displacement path x[k] [m] (seed 002 eqs 3.3-3.5).

    Starting from F = f0 at x[0], on each monotone stretch starting at (x_k, F_k):
    moving forward  F = Fc - (Fc - F_k) exp(-sigma0 (x - x_k) / Fc)    (3.3, 3.5; 3.3 has F_k = 0)
    moving backward F = -Fc + (F_k + Fc) exp(sigma0 (x - x_k) / Fc)    (3.4)
    The reversal points are taken where the direction of x changes.  Returns F[k] [N].
    """
    x = np.asarray(x, dtype=float)
    out = np.empty_like(x)
    out[0] = f0
    xk, fk, direction = x[0], f0, 0.0
    for k in range(1, len(x)):
        dx = x[k] - x[k - 1]
        d = math.copysign(1.0, dx) if dx != 0.0 else direction
        if d != direction:                     # a velocity reversal: new initial condition
            xk, fk, direction = x[k - 1], out[k - 1], d
        if direction > 0.0:
            out[k] = fc - (fc - fk) * math.exp(-sigma0 * (x[k] - xk) / fc)
        elif direction < 0.0:
            out[k] = -fc + (fk + fc) * math.exp(sigma0 * (x[k] - xk) / fc)
        else:
            out[k] = fk
    return out


@_jit
def _dahl_tyre_force(p, fx0, fy0, mu, vsx, vsy, dt):
    fx, fy = dahl_vector_update(fx0, fy0, vsx, vsy, dt, p[DP_SIGMA0_X], p[DP_SIGMA0_Y], mu,
                                p[DP_EXPONENT])
    return fx, fy, fx + p[DP_SIGMA1_X] * vsx, fy + p[DP_SIGMA1_Y] * vsy


@_jit
def dahl_tyre_step(p, state, fz, mu, vx, vy, vsx, vsy, dt, out):
    """Advance the Dahl tyre by one step and write Fx, Fy, dFx/dvsx, dFy/dvsy into ``out``.

    p      float64[DAHL_N_PARAMS] (``DahlTyreParams.vector()``)
    state  float64[2]: Fx/Fz, Fy/Fz [-]; advanced in place
    fz [N] vertical load, mu [-] road friction coefficient (Coulomb force = mu Fz),
    vx, vy [m/s] contact-point velocity (unused by the Dahl law), vsx = omega Re - Vx,
    vsy = -Vy [m/s] slip velocities, dt [s].  Conventions: module docstring.
    """
    if fz <= 0.0 or mu <= 0.0:
        state[0] = 0.0                      # unloaded: the bristles relax
        state[1] = 0.0
        for k in range(N_DYN_OUT):
            out[k] = 0.0
        return
    # The resultant force per unit load cannot exceed mu (a drop of mu unloads the bristles).
    f = math.hypot(state[0], state[1])
    if f > mu:
        state[0] *= mu / f
        state[1] *= mu / f
    fx0, fy0 = state[0], state[1]
    sx, sy, fxo, fyo = _dahl_tyre_force(p, fx0, fy0, mu, vsx, vsy, dt)
    h = _fd_step(vsx)
    fxp = _dahl_tyre_force(p, fx0, fy0, mu, vsx + h, vsy, dt)[2]
    fxm = _dahl_tyre_force(p, fx0, fy0, mu, vsx - h, vsy, dt)[2]
    k = _fd_step(vsy)
    fyp = _dahl_tyre_force(p, fx0, fy0, mu, vsx, vsy + k, dt)[3]
    fym = _dahl_tyre_force(p, fx0, fy0, mu, vsx, vsy - k, dt)[3]
    state[0] = sx
    state[1] = sy
    write_dyn_out(out, fz, fxo, fyo, fxp, fxm, h, fyp, fym, k)


@_jit
def dahl_tyre_steady(mu, vsx, vsy, sigma1_x=0.0, sigma1_y=0.0):
    """Closed-form steady state of the Dahl tyre per unit load: (Fx/Fz, Fy/Fz) (2.10 + 3.9).

    F/Fz = mu v/|v| + sigma1 v: Coulomb friction along the slip velocity at any slip.
    """
    s = math.hypot(vsx, vsy)
    if s == 0.0:
        return 0.0, 0.0
    return mu * vsx / s + sigma1_x * vsx, mu * vsy / s + sigma1_y * vsy


@dataclass(frozen=True)
class DahlParams:
    """Dahl friction element of the validation rig (seed 002 table 3.1 defaults)."""

    sigma0: float = param(1.0, unit="N/m", lo=0.0, lo_open=True, doc="rest stiffness sigma0")
    fc: float = param(1.0, unit="N", lo=0.0, lo_open=True, doc="Coulomb force Fc")
    exponent: float = param(1.0, unit="-", lo=0.0, lo_open=True, hi=10.0, doc="exponent i")
    sigma1: float = param(0.0, unit="N s/m", lo=0.0, doc="damping of eq 3.9")


@dataclass(frozen=True)
class DahlTyreParams:
    """Dahl tyre: stiffness and damping per unit load; the Coulomb force is mu Fz."""

    sigma0_x: float = param(400.0, unit="1/m", lo=0.0, lo_open=True,
                            doc="longitudinal stiffness per unit load (sigma0 Fz [N/m])")
    sigma0_y: float = param(250.0, unit="1/m", lo=0.0, lo_open=True, doc="lateral, per unit load")
    exponent: float = param(1.0, unit="-", lo=0.0, lo_open=True, hi=10.0, doc="Dahl exponent i")
    sigma1_x: float = param(0.0, unit="s/m", lo=0.0, doc="eq 3.9 damping per unit load, long.")
    sigma1_y: float = param(0.0, unit="s/m", lo=0.0, doc="eq 3.9 damping per unit load, lat.")

    def validate(self, source=None, prefix: str = "") -> None:
        if self.exponent != 1.0 and self.sigma0_x != self.sigma0_y:
            raise ConfigError(source, f"{prefix}.exponent" if prefix else "exponent", self.exponent,
                              "exponent != 1 needs sigma0_x == sigma0_y (exact vector update)")

    def vector(self) -> np.ndarray:
        """float64[DAHL_N_PARAMS] for :func:`dahl_tyre_step`."""
        self.validate()
        return np.array([self.sigma0_x, self.sigma0_y, self.exponent, self.sigma1_x, self.sigma1_y],
                        dtype=np.float64)
