"""Magic Formula tyre model (MF 5.2 / PAC2002, MF 6.1, MF 6.2), steady state.

The equations are those of Pacejka, *Tire and Vehicle Dynamics*, 3rd ed.
(2012), appendix 3 / section 4.3.2 (equation numbers ``4.E1`` ... ``4.E78`` in
the comments), with every deviation that MFeval 4.3.1 (Marco Furlan, BSD-3)
makes to match the TNO solver: the paper equations ``A48``, ``A54``-``A58``,
``A60`` of Besselink, Schmeitz & Pacejka (2010), the TNO equation-manual
MF 5.2 variants, the low-speed and limit handling, and the ``t * LFZO``
factor.  The aim is to reproduce MFeval's ``mfeval(..., useMode)`` output,
which the shared reference data checks to ~1e-12 relative.

Axis system and signs (ISO-W / TYDEX, as MFeval)
-------------------------------------------------
* x forward along the wheel heading in the road plane, z up, y to the left.
* ``kappa = (omega*Re - Vx) / Vx`` with the signed Vx (ISO 8855 / TYDEX):
  positive when driving forwards (wheel spins faster than it rolls), -1 for a
  locked wheel. Fx has the sign of kappa for Vx > 0; for Vx < 0 MFeval flips
  Fx, which with the signed definition gives the physical force in reverse.
* ``alpha = atan(Vy / |Vx|)`` with Vy the lateral velocity of the contact
  centre along +y.  **Positive alpha gives negative Fy** (the tyre pushes
  against the sliding direction): ``Kya`` (cornering stiffness) is negative
  for the usual negative PKY1, and Mz is positive (self-aligning) at small
  positive alpha.  Checked against MFeval 4.3.1 output.
* ``gamma``: inclination angle, a rotation about +x: positive when the wheel
  top leans to -y (right); camber thrust then points to -y.
* ``phit``: turn slip [1/m].
* ``My`` is negative (rolling resistance) when rolling forward.
* ``Vx < 0`` (reverse) is handled as MFeval: Fx (and My) flip sign.

Use mode (MFeval): hundreds 1 = limits and low-speed handling, 2 = none;
tens 1 = no alpha* (TNO), 2 = alpha* = tan(alpha)*sign(Vx), gamma* = sin(gamma);
units 1 = no turn slip, 2 = with turn slip.

Numba
-----
The physics lives in ``@njit`` functions over scalars and the float64
parameter vector ``p`` (indices ``PCX1``, ``FNOMIN``, ... generated below from
the one ordered key list in :mod:`vehsim.tyre.mfeval_defaults`).  They
allocate nothing and can be called from the plant's own ``@njit`` code:

* :func:`steady_state` fills ``out[OUT_FX]`` ... (``N_OUT`` values);
* :func:`effective_rolling_radius`;
* :func:`vertical_force`.

:meth:`MagicFormulaTyre.evaluate` loops over rows calling the same
:func:`steady_state`, so there is one definition of the model.

Modules: :mod:`.mf_base` (vector layouts, numba settings), :mod:`.mf_slip` (inputs, pure
and combined slip forces), :mod:`.mf_moments` (Mx, My, Mz), :mod:`.mf_vertical` (radii,
vertical force, contact patch, carcass); :func:`steady_state` here chains their sections
in MFeval's order.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehsim.config import MISSING
from vehsim.errors import ConfigError

from .mf_base import (  # noqa: F401  (the layouts are part of this module's interface)
    DEFAULTS, EPS, EXTRA_NAMES, INDEX, KEYS, MACHEPS, N_OUT, N_PARAMS, OUT_CONSTANTS, OUT_INDEX,
    OUT_NAMES, VALID_USE_MODES, export_indices, load_increment, mf_jit, pressure_increment, sign1,
)
from .mf_moments import (aligning_moment, overturning_moment, residual_coefficients, rolling_resistance,
                         trail_coefficients)
from .mf_slip import (decode_use_mode, gxa_weight, gyk_weight, kappa_induced_fy, parse_inputs, pure_fx, pure_fy,
                      slip_basics, turn_slip_spin)
from .mf_vertical import (  # noqa: F401  (effective_rolling_radius, vertical_force: public here)
    carcass, contact_patch, effective_rolling_radius, loaded_radius, re_iterate, re_of_omega, vertical_force,
)
from .mf_limits import REQUIRED, check_parameters
from .tir import FITTYP_VERSIONS, TirFile, read_tir

export_indices(globals())  # PCX1 = ..., FNOMIN = ... (numba freezes them as constants)
globals().update(OUT_CONSTANTS)  # OUT_FX = 0, OUT_FY = 1, ..., OUT_DFX_DKAPPA = 29


# --------------------------------------------------------------------------
# The steady-state model
# --------------------------------------------------------------------------
@mf_jit
def steady_state(p, fz, kappa, alpha, gamma, phit, vx, pressure, omega,
                 mu_scale_x, mu_scale_y, use_mode, out):
    """Steady-state Magic Formula forces and moments at one operating point.

    Parameters (SI, ISO-W axes, see module docstring)
        p          float64 parameter vector (``MagicFormulaTyre.p``)
        fz         vertical load [N] (negative -> 0)
        kappa      longitudinal slip [-], alpha slip angle [rad],
        gamma      inclination [rad], phit turn slip [1/m], vx [m/s]
        pressure   inflation pressure [Pa]; ``<= 0`` or NaN means INFLPRES
        omega      wheel spin rate [rad/s].  NaN (or exactly 0, as MFeval)
                   means "not given": omega is then estimated from kappa by
                   iterating Re (MFeval with 6/7 input columns).  A finite
                   non-zero value is used as given, together with kappa
                   (MFeval with 8 input columns): the plant passes both.
        mu_scale_x, mu_scale_y
                   multiply LMUX / LMUY.  Convention: road friction scaling
                   = mu_road / mu_test, where mu_test is the friction level of
                   the surface the .tir was measured on (normally 1.0; that
                   choice is the caller's).  1.0 reproduces the file.
        use_mode   MFeval useMode (111 ... 222).
        out        float64 array of length ``N_OUT``; filled with the MFeval
                   outputs at the ``OUT_*`` indices.  Nothing is allocated.

    The sections follow MFeval's doForcesAndMoments; the ``u*`` variables keep the inputs
    as given (before limits), which some sections and outputs use.
    """
    valid, limits, use_as, turnslip = decode_use_mode(use_mode)
    if not valid:
        for i in range(N_OUT):
            out[i] = np.nan
        return
    is52 = p[FITTYP] == 5.0 or p[FITTYP] == 6.0 or p[FITTYP] == 21.0
    is62 = p[FITTYP] == 62.0

    # ---------------- inputs (MFeval parseInputs) ----------------
    if fz < 0.0:
        fz = 0.0
    ufz, ugamma, uvx = fz, gamma, vx
    ukappa = kappa
    ualpha = 0.0 if vx == 0.0 else alpha
    fz, fz_low, kappa, ukappa_low, alpha, gamma, phit, pr, low, rs, rlin_k = parse_inputs(
        p, fz, kappa, alpha, gamma, phit, vx, pressure, limits)
    dpi = pressure_increment(p, pr)                                                     # (4.E2b)

    # spin rate and effective rolling radius (MFeval calculateRe)
    if omega == omega and omega != 0.0:
        om_in = omega
        om = omega + MACHEPS
        re, romega = re_of_omega(p, ufz, om, dpi)
    else:
        re, romega, om = re_iterate(p, ufz, ukappa, uvx, dpi)
        om_in = om

    fz0p, dfz = load_increment(p, fz)                                                   # (4.E1, 4.E2a)
    phi = 0.0
    epsilong = 0.0
    if turnslip:
        phi, epsilong = turn_slip_spin(p, dfz, alpha, gamma, phit, vx, om_in)
    alpha_s, gamma_s, alpha_p = slip_basics(alpha, gamma, vx, use_as)
    lmux = p[LMUX] * mu_scale_x      # LMUX* = LMUX' (LMUV = 0, Amu = 1)  (4.E7, 4.E8)
    lmuy = p[LMUY] * mu_scale_y

    # ---------------- forces: pure slip, then combined ----------------
    fx0, dfx0, mux, kxk = pure_fx(p, fz, kappa, gamma, vx, dfz, dpi, lmux, phi, turnslip, low, rs,
                                  limits, rlin_k)
    fy0, muy, kya, kyg0, shy, svy, by, cy, zeta2 = pure_fy(
        p, fz, alpha, alpha_s, gamma_s, vx, dfz, dpi, lmuy, phi, epsilong,
        turnslip, low, rs, limits, use_as, is52)
    gxa = gxa_weight(p, kappa, alpha_s, gamma_s, dfz, limits)
    fx = gxa * fx0                                                                      # (4.E50)
    dfx = gxa * dfx0  # Gxa's own (weak) dependence on kappa neglected
    svyk = kappa_induced_fy(p, fz, kappa, alpha_s, gamma_s, dfz, muy, zeta2)
    gyk = gyk_weight(p, kappa, alpha_s, gamma_s, dfz, limits)
    if low:
        svyk *= rs
    fy = gyk * fy0 + svyk                                                               # (4.E58)

    # ---------------- moments ----------------
    mx = overturning_moment(p, fz, fy, gamma, dpi)
    my = rolling_resistance(p, ufz, fx, uvx, ukappa, gamma, pr, is52)
    fzm = fz
    if limits:
        fzm = 0.0 if fz <= 0.0 else fz_low
    kya_p = kya + EPS * sign1(kya)                                                      # (4.E39)
    shf = shy + svy / kya_p                                                             # (4.E38)
    trail = trail_coefficients(p, fzm, dfz, dpi, gamma, gamma_s, alpha_s, lmuy, fz0p, phi, turnslip, limits)
    residual = residual_coefficients(p, fzm, dfz, dpi, gamma, gamma_s, alpha_s, vx, lmuy, by, cy, muy,
                                     gyk, zeta2, fz0p, phi, phit, epsilong, turnslip)
    # Fy0 at gamma = 0 (turn slip as in the mode), weighted by Gyk (4.E74)
    fy0_g0 = fy0
    if gamma_s != 0.0:
        fy0_g0 = pure_fy(p, fz, alpha, alpha_s, 0.0, vx, dfz, dpi, lmuy, phi, epsilong,
                         turnslip, low, rs, limits, use_as, is52)[0]
    mz, t, mzr = aligning_moment(p, fx, fy, gyk * fy0_g0, svyk, kappa, gamma, dfz, alpha_s + shf,
                                 trail, residual, alpha_p, kxk, kya_p, low, rs, is52)
    if limits and muy < 0.0:
        muy = -muy

    # ---------------- radii, contact patch, carcass ----------------
    rl, rho, cz = loaded_radius(p, gamma, om, romega, dpi, fx, fy, ufz, fz, fz_low, is62)
    a, b = contact_patch(p, ufz, dpi, is52)
    cxs, cys, sigmax, sigmay = carcass(p, fz, dfz, dpi, gamma, kxk, kya, fz0p, is52)

    out[OUT_FX] = fx
    out[OUT_DFX_DKAPPA] = dfx
    out[OUT_FY] = fy
    out[OUT_FZ] = ufz
    out[OUT_MX] = mx
    out[OUT_MY] = my
    out[OUT_MZ] = mz
    out[OUT_KAPPA] = ukappa_low
    out[OUT_ALPHA] = ualpha
    out[OUT_GAMMA] = ugamma
    out[OUT_PHIT] = phit
    out[OUT_VX] = uvx
    out[OUT_P] = pr
    out[OUT_RE] = re
    out[OUT_RHO] = rho
    out[OUT_2A] = 2.0 * a
    out[OUT_T] = t
    out[OUT_MUX] = mux
    out[OUT_MUY] = muy
    out[OUT_OMEGA] = om
    out[OUT_RL] = rl
    out[OUT_2B] = 2.0 * b
    out[OUT_MZR] = mzr
    out[OUT_CX] = cxs
    out[OUT_CY] = cys
    out[OUT_CZ] = cz
    out[OUT_KYA] = kya
    out[OUT_SIGMAX] = sigmax
    out[OUT_SIGMAY] = sigmay
    out[OUT_KXK] = kxk


@mf_jit
def _evaluate_rows(p, inputs, mu_x, mu_y, use_mode, out):
    """Loop of steady_state over rows of inputs[:, Fz kappa alpha gamma phit Vx P omega]."""
    for i in range(inputs.shape[0]):
        steady_state(p, inputs[i, 0], inputs[i, 1], inputs[i, 2], inputs[i, 3], inputs[i, 4],
                     inputs[i, 5], inputs[i, 6], inputs[i, 7], mu_x, mu_y, use_mode, out[i])


# --------------------------------------------------------------------------
# Python-side object
# --------------------------------------------------------------------------
def _check_use_mode(use_mode, source) -> int:
    if int(use_mode) != use_mode or int(use_mode) not in VALID_USE_MODES:
        raise ConfigError(source, "use_mode", use_mode,
                          f"one of {VALID_USE_MODES} (hundreds: 1 limits on / 2 off; tens: 1 no alpha* / "
                          "2 alpha*; units: 1 no turn slip / 2 turn slip)")
    return int(use_mode)


@dataclass(frozen=True, eq=False)
class MagicFormulaTyre:
    """A Magic Formula tyre: the resolved parameter vector of one .tir file."""

    name: str
    source: Path
    fittyp: int
    version: str
    p: np.ndarray
    side: str = "LEFT"  # TYRESIDE of the file: the side its coefficients were measured on

    # ---- construction ----
    @classmethod
    def from_tir(cls, path: str | Path) -> "MagicFormulaTyre":
        """Read a .tir file; the keys of ``mf_limits.REQUIRED`` must be given, other absent keys
        take MFeval readTIR's defaults."""
        tir = read_tir(path)
        return cls.from_tirfile(tir)

    @classmethod
    def from_tirfile(cls, tir: TirFile) -> "MagicFormulaTyre":
        path = tir.path
        flat = tir.flat()
        p = DEFAULTS.copy()
        for key, value in flat.items():
            idx = INDEX.get(key)
            if idx is None:
                continue  # string field, or a key MFeval does not use (e.g. LGAX)
            if isinstance(value, str):
                raise ConfigError(path, key, value, "a number")
            p[idx] = value
        for key in REQUIRED:
            if key not in flat:
                raise ConfigError(path, key, MISSING, "must be given in the file (vehsim.tyre.mf_limits: "
                                  "geometry, vertical data and the core force coefficients)")
        _validate(path, p)
        p.flags.writeable = False
        fittyp = int(p[FITTYP])
        side = str(flat.get("TYRESIDE", "LEFT")).strip("'\" ").upper()
        if side not in ("LEFT", "RIGHT"):
            raise ConfigError(path, "TYRESIDE", side, "LEFT or RIGHT")
        return cls(name=path.stem, source=path, fittyp=fittyp, version=FITTYP_VERSIONS[fittyp], p=p,
                   side=side)

    def param(self, key: str) -> float:
        """Resolved value of one parameter, by .tir key (MASS1 = tyre mass)."""
        try:
            return float(self.p[INDEX[key.upper()]])
        except KeyError:
            raise ConfigError(self.source, key, None, "a Magic Formula parameter name") from None

    def with_params(self, **values: float) -> "MagicFormulaTyre":
        """A copy with some parameters replaced (e.g. asymmetry terms zeroed)."""
        p = self.p.copy()
        for key, value in values.items():
            if key.upper() not in INDEX:
                raise ConfigError(self.source, key, value, "a Magic Formula parameter name")
            p[INDEX[key.upper()]] = float(value)
        _validate(self.source, p)
        p.flags.writeable = False
        return MagicFormulaTyre(self.name, self.source, self.fittyp, self.version, p, self.side)

    # ---- convenient properties ----
    unloaded_radius = property(lambda self: float(self.p[UNLOADED_RADIUS]), doc="R0 [m]")
    width = property(lambda self: float(self.p[WIDTH]), doc="nominal section width [m]")
    rim_radius = property(lambda self: float(self.p[RIM_RADIUS]), doc="rim radius [m]")
    fnomin = property(lambda self: float(self.p[FNOMIN]), doc="nominal load FNOMIN [N]")
    vertical_stiffness = property(lambda self: float(self.p[VERTICAL_STIFFNESS]), doc="[N/m]")
    vertical_damping = property(lambda self: float(self.p[VERTICAL_DAMPING]), doc="[N s/m]")
    vxlow = property(lambda self: float(self.p[VXLOW]), doc="low-speed threshold VXLOW [m/s]")
    longvl = property(lambda self: float(self.p[LONGVL]), doc="measurement speed LONGVL [m/s]")
    nompres = property(lambda self: float(self.p[NOMPRES]), doc="nominal pressure [Pa]")
    inflpres = property(lambda self: float(self.p[INFLPRES]), doc="inflation pressure [Pa]")
    mass = property(lambda self: float(self.p[MASS1]), doc="tyre mass [kg]")
    iyy = property(lambda self: float(self.p[IYY]), doc="spin inertia [kg m^2]")

    @property
    def ranges(self) -> dict[str, tuple[float, float]]:
        """Validity ranges of the file: Fz [N], kappa [-], alpha, gamma [rad], P [Pa]."""
        p = self.p
        return {"Fz": (float(p[FZMIN]), float(p[FZMAX])), "kappa": (float(p[KPUMIN]), float(p[KPUMAX])),
                "alpha": (float(p[ALPMIN]), float(p[ALPMAX])), "gamma": (float(p[CAMMIN]), float(p[CAMMAX])),
                "P": (float(p[PRESMIN]), float(p[PRESMAX]))}

    # ---- evaluation ----
    def evaluate(self, Fz, kappa, alpha, gamma, phit, Vx, P=None, omega=None, use_mode=111,
                 mu_scale_x=1.0, mu_scale_y=1.0) -> dict[str, np.ndarray]:
        """MFeval-compatible evaluation over broadcast arrays of inputs.

        Returns {name: array} for the outputs in ``OUT_NAMES`` (MFeval names:
        Fx Fy Fz Mx My Mz kappa alpha gamma phit Vx P Re rho 2a t mux muy omega
        Rl 2b Mzr Cx Cy Cz Kya sigmax sigmay Kxk).  P None/NaN/<=0 -> INFLPRES;
        omega None/NaN -> estimated per row by iterating Re to convergence.
        """
        use_mode = _check_use_mode(use_mode, self.source)
        nan = np.nan
        arrays = np.broadcast_arrays(*[np.asarray(v, dtype=np.float64) for v in (
            Fz, kappa, alpha, gamma, phit, Vx, nan if P is None else P, nan if omega is None else omega)])
        shape = arrays[0].shape
        inputs = np.ascontiguousarray(np.stack([a.ravel() for a in arrays], axis=1))
        out = np.empty((inputs.shape[0], N_OUT), dtype=np.float64)
        _evaluate_rows(self.p, inputs, float(mu_scale_x), float(mu_scale_y), use_mode, out)
        return {name: out[:, i].reshape(shape) for name, i in OUT_INDEX.items()}


def _validate(path, p: np.ndarray) -> None:
    check_parameters(path, p, INDEX)


# --------------------------------------------------------------------------
# Linear-model helpers
# --------------------------------------------------------------------------
def static_deflection(tyre: MagicFormulaTyre, fz: float) -> float:
    """Radial deflection [m] that carries ``fz`` [N] at rest: the tyre's own (possibly
    nonlinear) vertical force law, :func:`vertical_force`, inverted."""
    # Bisection, not scipy's brentq: the force rises with deflection, 43 halvings reach 1e-13 m,
    # and every run solves this while importing scipy.optimize would take 0.3-0.8 s.
    lo, hi = 1e-12, 0.5 * tyre.unloaded_radius
    if vertical_force(tyre.p, hi, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0) < fz:
        raise ValueError(f"the tyre cannot carry {fz:g} N within half its radius")
    while hi - lo > 1e-13:
        mid = 0.5 * (lo + hi)
        if vertical_force(tyre.p, mid, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0) < fz:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def cornering_stiffness(tyre: MagicFormulaTyre, fz) -> np.ndarray:
    """|Kya| = |dFy0/dalpha| at zero slip and camber [N/rad] (4.E25), nominal pressure.

    Returned as a positive magnitude (Fy itself is negative for positive
    alpha in ISO-W).
    """
    r = tyre.evaluate(fz, 0.0, 0.0, 0.0, 0.0, tyre.longvl, P=tyre.nompres, use_mode=111)
    return np.abs(r["Kya"])


def longitudinal_slip_stiffness(tyre: MagicFormulaTyre, fz) -> np.ndarray:
    """Kxk = dFx0/dkappa at zero slip and camber [N] (per unit slip) (4.E15), positive magnitude."""
    r = tyre.evaluate(fz, 0.0, 0.0, 0.0, 0.0, tyre.longvl, P=tyre.nompres, use_mode=111)
    return np.abs(r["Kxk"])
