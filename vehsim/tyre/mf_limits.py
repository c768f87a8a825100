"""What vehsim requires of a Magic Formula ``.tir`` file: the keys it must give, and the
physical range of the parameters a bad value of which would run without a word.

Required (:data:`REQUIRED`): ``FITTYP``; the geometry and vertical data (UNLOADED_RADIUS,
WIDTH, FNOMIN, VERTICAL_STIFFNESS); and the core force coefficients (PCX1, PDX1, PKX1: shape,
peak friction and slip stiffness of Fx; PCY1, PDY1, PKY1 of Fy). A file without them would
run on readTIR's defaults for another tyre. Every other absent key takes MFeval readTIR's
default (:mod:`vehsim.tyre.mfeval_defaults`), as MFeval does.

Ranges (:data:`LIMITS`) span road tyres from a small city car's to a truck's (FNOMIN of
100 N to 1 MN, radius 0.1 to 2 m); the MF scaling factors (``L*``) lie in [0, 100], those
that divide or scale the whole force (LFZO, LMUX, LMUY, LCX, LCY, LKX, LKY) above 0. The
Magic Formula coefficients (PCX1 ... QBZ10, RBY4, Q_FYS3, ...) have no physical range of
their own; |value| <= 1e6 catches a typo or a unit slip (the largest in MFeval's example
files is 8.8e4), and no parameter of any kind exceeds 1e9 in SI units.
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

import numpy as np

from vehsim.errors import ConfigError

from .mfeval_defaults import MANDATORY, PARAMETERS

REQUIRED = (*MANDATORY, "UNLOADED_RADIUS", "WIDTH", "FNOMIN", "VERTICAL_STIFFNESS",
            "PCX1", "PDX1", "PKX1", "PCY1", "PDY1", "PKY1")


class Limit(NamedTuple):
    """[lo, hi] in ``unit`` (``lo_open``: lo excluded); ``magnitude``: the range of |value|
    (a coefficient whose sign is a convention, e.g. PKY1 < 0 in ISO files)."""

    lo: float
    hi: float
    unit: str = ""
    lo_open: bool = False
    magnitude: bool = False

    def admits(self, v: float) -> bool:
        a = abs(v) if self.magnitude else v
        return math.isfinite(v) and (a > self.lo if self.lo_open else a >= self.lo) and a <= self.hi

    def describe(self) -> str:
        what = "|value| in " if self.magnitude else "allowed "
        return f"{what}{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}] {self.unit}".rstrip()


_SCALING = tuple(k for k, _, _ in PARAMETERS
                 if k.startswith("L") and k not in ("LONGVL", "LONGITUDINAL_STIFFNESS", "LATERAL_STIFFNESS"))
_DIVIDING = ("LFZO", "LMUX", "LMUY", "LCX", "LCY", "LKX", "LKY")

LIMITS: dict[str, Limit] = {
    "UNLOADED_RADIUS": Limit(0.1, 2.0, "m"),
    "WIDTH": Limit(0.02, 1.5, "m"),
    "RIM_RADIUS": Limit(0.0, 2.0, "m"),
    "FNOMIN": Limit(100.0, 1e6, "N"),
    "VERTICAL_STIFFNESS": Limit(1e4, 1e8, "N/m"),
    "VERTICAL_DAMPING": Limit(0.0, 1e6, "N s/m"),
    "LONGVL": Limit(0.1, 100.0, "m/s"),
    "VXLOW": Limit(0.0, 10.0, "m/s", lo_open=True),
    "NOMPRES": Limit(1e3, 1e7, "Pa", lo_open=True),
    "INFLPRES": Limit(1e3, 1e7, "Pa", lo_open=True),
    "MASS1": Limit(0.0, 5000.0, "kg"),
    "IXX": Limit(0.0, 1e4, "kg m^2"),
    "IYY": Limit(0.0, 1e4, "kg m^2"),
    "FZMIN": Limit(0.0, 1e7, "N"),
    "PCX1": Limit(0.0, 10.0, "(shape factor)", lo_open=True),
    "PCY1": Limit(0.0, 10.0, "(shape factor)", lo_open=True),
    "PDX1": Limit(0.0, 10.0, "(peak friction)", lo_open=True),
    "PDY1": Limit(0.01, 10.0, "(peak friction)", magnitude=True),
    "PKX1": Limit(0.0, 1000.0, "(slip stiffness / Fz)", lo_open=True),
    "PKY1": Limit(0.01, 1000.0, "(cornering stiffness / FNOMIN)", magnitude=True),
    **{k: Limit(0.0, 100.0, "(scaling factor)", lo_open=k in _DIVIDING) for k in _SCALING},
}
_COEFFICIENT = re.compile(r"[PQRS][A-Z]{1,5}\d{1,2}|Q_[A-Z0-9_]+")
LIMITS |= {k: Limit(0.0, 1e6, magnitude=True) if _COEFFICIENT.fullmatch(k)
           else Limit(0.0, 1e9, "(SI units)", magnitude=True)
           for k, _, _ in PARAMETERS if k not in LIMITS}


def check_parameters(path, p: np.ndarray, index: dict[str, int]) -> None:
    """ConfigError naming ``path``, the key, its value and its range, for the first value of
    ``p`` (the resolved parameter vector, laid out by ``index``) outside :data:`LIMITS` or
    the cross-parameter rules (validity ranges ordered, the vertical model's Q_FZ2)."""
    def value(key: str) -> float:
        return float(p[index[key]])

    def need(key, ok, allowed):
        if not (math.isfinite(value(key)) and ok(value(key))):
            raise ConfigError(path, key, value(key), allowed)

    need("FITTYP", lambda v: v in (5, 6, 21, 61, 62), "one of 5, 6, 21, 61, 62")
    for key, limit in LIMITS.items():
        need(key, limit.admits, limit.describe())
    r0 = value("UNLOADED_RADIUS")
    need("RIM_RADIUS", lambda v: v < r0, f"below UNLOADED_RADIUS = {r0:g} m")
    for lo, hi in (("FZMIN", "FZMAX"), ("KPUMIN", "KPUMAX"), ("ALPMIN", "ALPMAX"),
                   ("CAMMIN", "CAMMAX"), ("PRESMIN", "PRESMAX")):
        vlo = value(lo)
        need(hi, lambda v, vlo=vlo: v > vlo, f"> {lo} = {vlo:g}")
    # the vertical model's quadratic in the deflection needs a real root (bounded by LIMITS)
    top = (value("VERTICAL_STIFFNESS") * value("UNLOADED_RADIUS") / value("FNOMIN")) ** 2 / 4
    need("Q_FZ2", lambda v: v <= top, f"<= (VERTICAL_STIFFNESS*UNLOADED_RADIUS/FNOMIN)^2/4 = {top:.6g}")
