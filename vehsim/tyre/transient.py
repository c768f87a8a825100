"""First-order transient slip for the Magic Formula (carcass deflection / relaxation length).

Pacejka, *Tire and Vehicle Dynamics*, 3rd ed. (2012), sec. 7.2 (single contact point
transient model) and the MF-Tyre relaxation lengths of :mod:`vehsim.tyre.magic_formula`:
MF 5.2 sigma_x, sigma_y from PTX1-3 / PTY1-2; MF 6.x sigma_x = Kxk / Cx, sigma_y = |Kya| / Cy
(LONGITUDINAL_STIFFNESS, LATERAL_STIFFNESS).  ``steady_state`` returns them at
``OUT_SIGMAX``, ``OUT_SIGMAY``.

Deflections u (longitudinal), v (lateral) [m] of the contact point relative to the wheel:

    du/dt = vsx - |Vx| u / sigma_x,        kappa' = u / sigma_x            (Pacejka 7.x)
    dv/dt = vsy - |Vx| v / sigma_y,        tan(alpha') = -v / sigma_y

with this package's slip velocities vsx = omega Re - Vx and vsy = -Vy (see
:mod:`vehsim.tyre.dahl`); in steady state kappa' = vsx/|Vx| and tan(alpha') = Vy/|Vx|, the
Magic Formula's own slips.  The forces are the steady Magic Formula at (kappa', alpha').

Update: for inputs held over the step each equation is linear, dq/dt = vs - a q with
a = |Vx| / sigma, and takes the exact exponential update (stable for any speed and dt; at
Vx = 0 it integrates the slip velocity, i.e. the deflection is a spring of stiffness Cx, Cy).

Low-speed damping (Pacejka 2012, sec. 7.2, the k_Vlow term of MF-Tyre): at standstill the
deflection spring and the wheel/vehicle masses form an undamped oscillator.  Below V_low the
slip gets a damping part proportional to the deflection rate,

    kappa'  = u / sigma_x + (k_Vlow / Kxk) du/dt,
    tan(alpha') = -(v / sigma_y + (k_Vlow / |Kya|) dv/dt),
    k_Vlow = k_Vlow0 (1 + cos(pi |Vx| / V_low)) / 2  for |Vx| < V_low, else 0,

i.e. a damping force of about k_Vlow times the deflection rate in the linear range, faded out
smoothly with speed.  The rates are the ODE right-hand sides at the new state.  k_Vlow0 and
V_low are parameters here (:class:`TransientParams`; the numbers are our defaults, tune them to
the vehicle).

Wind-up limit.  At standstill the deflection equation has no relaxation (a = 0): a wheel
spinning on the spot would wind the carcass up without bound and unwind it only by spinning
back.  So each deflection is bounded by the larger of

    3 mu Fz / C           three times the deflection at which the linear force reaches the
                          friction limit (``windup``): the bound at (near) zero slip velocity;
    sigma |vs| / VXLOW    the steady deflection sigma |vs| / |Vx| of the current slip velocity,
                          with |Vx| not below the MF's own low-speed reference VXLOW.

The second term is what keeps the model a relaxation model at speed: for |Vx| >= VXLOW it is
never below the steady deflection, so once slip is steady kappa', alpha' are the steady slips
and the forces the steady MF's at any slip, locked and spinning wheels included (a bound of
3 mu Fz / C alone caps kappa' at about 3 mu Fz / Kxk ~ 0.16 and gives near-peak friction on a
locked wheel).  At speed it cuts a deflection only if the slip velocity falls by more than
|Vx| / VXLOW within a relaxation time.  Below VXLOW the transient slip is capped at |vs| /
VXLOW, the slip the MF's low-speed handling would use, and when a wheel stops spinning the
deflection drops with the slip velocity to the first bound.

The Magic Formula is evaluated at Vx_eval = max(|Vx|, VXLOW) > 0 with kappa', alpha', so its
low-speed reduction (use mode 1xx) does not remove the force at standstill; the transient
states already give the physical low-speed behaviour.  Fx then has the sign of u (of vsx), Fy
the sign of v (of vsy) for either direction of travel.  My from the MF is for forward rolling;
the caller flips it with the sign of omega.

Plant-facing kernel :func:`mf_transient_step`; state float64[8] (``MFT_N_STATE``):
``[u, v, sigma_x, sigma_y, Kxk, |Kya|, mu_x, mu_y]`` -- the deflections [m] plus a cache of
the previous step's MF relaxation lengths [m], slip stiffnesses [N, N/rad] and friction
coefficients (zero cache: one extra MF evaluation to fill it), so one MF evaluation per step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehsim.jitcache import numba  # numba, with the kernel cache keyed to this source
from vehsim.config import param

from .dahl import DYN_OUT_DFX_DVSX, DYN_OUT_DFY_DVSY, DYN_OUT_FX, DYN_OUT_FY, DYN_OUT_MZ, N_DYN_OUT
from .magic_formula import (OUT_DFX_DKAPPA, OUT_FX, OUT_FY, OUT_KXK, OUT_KYA,
                            OUT_MUX, OUT_MUY, OUT_MZ, OUT_SIGMAX, OUT_SIGMAY, VXLOW,
                            steady_state)

_jit = numba.njit(cache=True)

MFT_U, MFT_V, MFT_SIGX, MFT_SIGY, MFT_KXK, MFT_KYA, MFT_MUX, MFT_MUY = range(8)
MFT_N_STATE = 8
TP_KVLOW0 = 0   # [N s/m]
TP_VLOW = 1     # [m/s]
TP_WINDUP = 2   # [-]
TRANSIENT_N_PARAMS = 3


@dataclass(frozen=True)
class TransientParams:
    """Low-speed damping and wind-up limit of the transient-slip model."""

    k_vlow0: float = param(2000.0, unit="N s/m", lo=0.0, doc="low-speed damping at standstill")
    v_low: float = param(2.5, unit="m/s", lo=0.0, lo_open=True, doc="damping fades out by V_low")
    windup: float = param(3.0, unit="-", lo=1.0, doc="deflection limit / linear saturation deflection")

    def vector(self) -> np.ndarray:
        return np.array([self.k_vlow0, self.v_low, self.windup], dtype=np.float64)


@_jit
def _relax(q, vs, a, dt):
    """Exact update of dq/dt = vs - a q over dt; returns (q_new, dq/dt at q_new, dq_new/dvs)."""
    x = a * dt
    if x < 1e-12:
        phi = dt
        q_new = q + vs * dt
    else:
        phi = -math.expm1(-x) / a
        q_new = q * math.exp(-x) + vs * phi
    return q_new, vs - a * q_new, phi


@_jit
def _windup(q, phi, vs, q_friction, gain):
    """Deflection q [m] bounded by max(q_friction, gain |vs|) (module docstring, gain =
    sigma / VXLOW [s]); returns (q, dq/dvs)."""
    q_slip = gain * abs(vs)
    if abs(q) <= max(q_friction, q_slip):
        return q, phi
    if q_friction >= q_slip:
        return math.copysign(q_friction, q), 0.0
    return math.copysign(q_slip, q), gain if q * vs > 0.0 else -gain


@_jit
def mf_transient_step(p, tp, state, fz, mu_x, mu_y, vx, vy, vsx, vsy, gamma, omega, pressure,
                      use_mode, dt, mf_out, out):
    """Advance the transient-slip states by one step and evaluate the Magic Formula.

    p        MF parameter vector (``MagicFormulaTyre.p``); tp ``TransientParams.vector()``
    state    float64[MFT_N_STATE] (module docstring), advanced in place
    fz [N], mu_x, mu_y [-] MF friction scales (as ``steady_state``), vx, vy [m/s] contact-point
    velocity, vsx = omega Re - Vx, vsy = -Vy [m/s], gamma [rad], omega [rad/s], pressure [Pa],
    use_mode (MFeval), dt [s].
    mf_out   float64[N_OUT]: all MF outputs at the transient slips (Fx, Fy, Mz, My, ...)
    out      float64[N_DYN_OUT]: Fx, Fy, Mz and dFx/dvsx, dFy/dvsy of this step [N s/m]
    """
    if fz <= 0.0:
        state[MFT_U] = 0.0
        state[MFT_V] = 0.0
        for k in range(N_DYN_OUT):
            out[k] = 0.0
        for k in range(mf_out.shape[0]):
            mf_out[k] = 0.0
        return
    vx_eval = max(abs(vx), p[VXLOW])
    om = abs(omega)
    if state[MFT_SIGX] <= 0.0:                        # empty cache: fill it at zero slip
        steady_state(p, fz, 0.0, 0.0, gamma, 0.0, vx_eval, pressure, om, mu_x, mu_y, use_mode, mf_out)
        _cache(state, mf_out)
    sigx, sigy = state[MFT_SIGX], state[MFT_SIGY]
    kxk, kya = state[MFT_KXK], state[MFT_KYA]
    speed = abs(vx)
    u, udot, phix = _relax(state[MFT_U], vsx, speed / sigx, dt)
    v, vdot, phiy = _relax(state[MFT_V], vsy, speed / sigy, dt)
    # wind-up limit (module docstring): Cx = Kxk / sigma_x
    u, phix = _windup(u, phix, vsx, tp[TP_WINDUP] * state[MFT_MUX] * fz * sigx / kxk, sigx / p[VXLOW])
    v, phiy = _windup(v, phiy, vsy, tp[TP_WINDUP] * state[MFT_MUY] * fz * sigy / kya, sigy / p[VXLOW])
    kv = 0.0
    if speed < tp[TP_VLOW]:
        kv = 0.5 * tp[TP_KVLOW0] * (1.0 + math.cos(math.pi * speed / tp[TP_VLOW]))
    kappa_t = u / sigx + kv / kxk * udot
    tan_a = -(v / sigy + kv / kya * vdot)
    alpha_t = math.atan(tan_a)
    steady_state(p, fz, kappa_t, alpha_t, gamma, 0.0, vx_eval, pressure, om, mu_x, mu_y, use_mode,
                 mf_out)
    state[MFT_U] = u
    state[MFT_V] = v
    # chain rule: d kappa'/d vsx = phi/sigma + kv/Kxk (1 - a phi)
    dk = phix / sigx + kv / kxk * (1.0 - speed / sigx * phix)
    da = phiy / sigy + kv / kya * (1.0 - speed / sigy * phiy)        # d(-tan alpha')/d vsy
    # dFy/d(alpha') ~ Kya (<0) in the linear range, d alpha'/d(tan) = cos^2(alpha')
    ca = math.cos(alpha_t)
    out[DYN_OUT_FX] = mf_out[OUT_FX]
    out[DYN_OUT_FY] = mf_out[OUT_FY]
    out[DYN_OUT_MZ] = mf_out[OUT_MZ]
    out[DYN_OUT_DFX_DVSX] = mf_out[OUT_DFX_DKAPPA] * dk
    out[DYN_OUT_DFY_DVSY] = kya * ca * ca * da
    _cache(state, mf_out)


@_jit
def _cache(state, mf_out):
    state[MFT_SIGX] = max(mf_out[OUT_SIGMAX], 1e-6)
    state[MFT_SIGY] = max(mf_out[OUT_SIGMAY], 1e-6)
    state[MFT_KXK] = max(abs(mf_out[OUT_KXK]), 1e-6)
    state[MFT_KYA] = max(abs(mf_out[OUT_KYA]), 1e-6)
    state[MFT_MUX] = max(abs(mf_out[OUT_MUX]), 1e-6)
    state[MFT_MUY] = max(abs(mf_out[OUT_MUY]), 1e-6)
