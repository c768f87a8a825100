"""What every Magic Formula module shares: the vector layouts, the numba settings, sign helpers.

The parameter vector ``p`` has one slot per key of the ordered list in
:mod:`vehsim.tyre.mfeval_defaults`; :func:`export_indices` defines ``PCX1``, ``FNOMIN``, ...
as module constants (numba freezes them into the kernels).  The output vector has
MFeval's column order (without iKya) plus dFx/dkappa.
"""

from __future__ import annotations

import math

import numpy as np

from vehsim.jitcache import numba  # numba, with the kernel cache keyed to this source
from .mfeval_defaults import PARAMETERS

# --------------------------------------------------------------------------
# Parameter vector layout: one ordered list, one index constant per key.
# --------------------------------------------------------------------------
KEYS: tuple[str, ...] = tuple(k for k, _, _ in PARAMETERS)
DEFAULTS: np.ndarray = np.array([v for _, v, _ in PARAMETERS], dtype=np.float64)
N_PARAMS: int = len(KEYS)
INDEX: dict[str, int] = {k: i for i, k in enumerate(KEYS)}

# --------------------------------------------------------------------------
# Output vector layout (MFeval's column order, without iKya).
# --------------------------------------------------------------------------
OUT_NAMES: tuple[str, ...] = (
    "Fx", "Fy", "Fz", "Mx", "My", "Mz",
    "kappa", "alpha", "gamma", "phit", "Vx", "P",
    "Re", "rho", "2a", "t", "mux", "muy", "omega", "Rl", "2b", "Mzr",
    "Cx", "Cy", "Cz", "Kya", "sigmax", "sigmay", "Kxk",
)
# Beyond MFeval's outputs: the local longitudinal slip stiffness dFx/dkappa [N] at the
# operating point (pure-slip derivative times Gxa), which the plant uses to integrate the
# wheel spin implicitly.
EXTRA_NAMES: tuple[str, ...] = ("dFx_dkappa",)
N_OUT: int = len(OUT_NAMES) + len(EXTRA_NAMES)
OUT_INDEX: dict[str, int] = {n: i for i, n in enumerate(OUT_NAMES + EXTRA_NAMES)}
#: OUT_FX = 0, OUT_FY = 1, ... OUT_KXK = 28 (MFeval names upper-cased), OUT_DFX_DKAPPA = 29.
OUT_CONSTANTS: dict[str, int] = {"OUT_" + n.upper(): i for n, i in OUT_INDEX.items()}


def export_indices(namespace: dict) -> None:
    """Define ``PCX1 = ...``, ``FNOMIN = ...`` (one per .tir key) in a module's namespace."""
    assert not set(INDEX) & set(namespace), "a .tir key collides with a module name"
    namespace.update(INDEX)


export_indices(globals())

VALID_USE_MODES = (111, 112, 121, 122, 211, 212, 221, 222)

EPS = 1e-6                       # epsilon of (4.E6a) etc., as MFeval
MACHEPS = 2.220446049250313e-16  # MATLAB eps, MFeval adds it to a given omega
PI = math.pi

#: The decorator of every Magic Formula kernel: numpy's error model (x / 0 gives inf or NaN
#: as in MATLAB, no exception) and strict IEEE arithmetic, so results match MFeval's.
mf_jit = numba.njit(cache=True, error_model="numpy", fastmath=False)
#: The same for the sections of :func:`~vehsim.tyre.magic_formula.steady_state`, inlined into
#: it in numba's IR: as separate calls (passing ``p`` and result tuples) a call measured ~5 %
#: slower, and LLVM then also chose other (equally valid) NaN signs in Mz.
mf_section = numba.njit(cache=True, error_model="numpy", fastmath=False, inline="always")


@mf_jit
def sign(x):
    """MATLAB sign(): -1, 0 or +1."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@mf_jit
def sign1(x):
    """sign(x) with sign(0) = 1 (used to keep denominators away from zero)."""
    return -1.0 if x < 0.0 else 1.0


@mf_section
def clamp(x, lo, hi):
    """x limited to [lo, hi]; NaN stays NaN (as MFeval's comparisons)."""
    if x < lo:
        x = lo
    if x > hi:
        x = hi
    return x


@mf_section
def pressure_increment(p, pr):
    """dpi = (P - NOMPRES) / NOMPRES (4.E2b)."""
    return (pr - p[NOMPRES]) / p[NOMPRES]


@mf_section
def load_increment(p, fz):
    """Scaled nominal load Fz0' = LFZO FNOMIN (4.E1) and dfz = (Fz - Fz0') / Fz0' (4.E2a)."""
    fz0p = p[LFZO] * p[FNOMIN]
    return fz0p, (fz - fz0p) / fz0p
