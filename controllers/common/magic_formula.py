"""The ECU's Magic Formula: steady-state Fx, Fy of pure and combined slip over arrays.

An independent, vectorised writing of the MF 6.1 force equations (Pacejka 2012, 4.E1-4.E67;
seed 000 eqs 6-8 are the pure-slip core) for the ECU's models: every argument broadcasts, so
one call evaluates the four wheels at every sigma point of a filter. It reads the ECU's own
``.tir`` parameters (:attr:`vehsim.ecu_api.TyreData.params`) and never the plant's kernels.

What it leaves out, because the ECU does not measure it: camber (gamma = 0, so the MF 5.2
and 6.1 forms coincide), turn slip, the low-speed blending below VXLOW and the transient
relaxation. The pressure is the file's INFLPRES. Friction scales as the plant's does:
LMUX* = LMUX mu / mu_test, LMUY* = LMUY mu / mu_test (``mu`` the road's friction, ``mu_test``
that of the surface the file was measured on). A wheel on the other side than the file's
TYRESIDE is the mirror image: alpha and Fy change sign (``side`` = -1).

Units: loads [N], slip ratio kappa [-], slip angle alpha [rad] (ISO-W: a positive alpha gives
a negative Fy), forces [N].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

EPS = 1e-6   # MFeval's epsilon against a division by zero (4.E6a and the like)

# The keys this module reads (MFeval readTIR names).
_KEYS = (
    "FNOMIN", "LFZO", "NOMPRES", "INFLPRES",
    "PCX1", "PDX1", "PDX2", "PEX1", "PEX2", "PEX3", "PEX4", "PKX1", "PKX2", "PKX3", "PHX1", "PHX2",
    "PVX1", "PVX2", "PPX1", "PPX2", "PPX3", "PPX4",
    "PCY1", "PDY1", "PDY2", "PEY1", "PEY2", "PEY3", "PKY1", "PKY2", "PKY4", "PHY1", "PHY2",
    "PVY1", "PVY2", "PPY1", "PPY2", "PPY3", "PPY4",
    "RBX1", "RBX2", "RCX1", "REX1", "REX2", "RHX1",
    "RBY1", "RBY2", "RBY3", "RCY1", "REY1", "REY2", "RHY1", "RHY2", "RVY1", "RVY2", "RVY4", "RVY5", "RVY6",
    "LCX", "LEX", "LKX", "LHX", "LVX", "LMUX", "LCY", "LEY", "LKY", "LHY", "LVY", "LMUY",
    "LXAL", "LYKA", "LVYKA", "QSY1", "UNLOADED_RADIUS",
)


@dataclass(frozen=True)
class MagicFormula:
    """The parameters the ECU's force equations need (a .tir's values by key) and the
    friction level of its test surface ``mu_test`` [-]."""

    p: Mapping[str, float]
    mu_test: float = 1.0

    @classmethod
    def from_params(cls, params: Mapping[str, float], mu_test: float = 1.0) -> MagicFormula:
        missing = [k for k in _KEYS if k not in params]
        if missing:
            raise KeyError(f"tyre parameters lack {', '.join(missing)}")
        return cls({k: float(params[k]) for k in _KEYS}, float(mu_test))

    def forces(self, fz, kappa, alpha, mu, side=1.0) -> tuple[np.ndarray, np.ndarray]:
        """Combined-slip (Fx, Fy) [N] at loads ``fz`` [N], slip ``kappa`` [-], slip angle
        ``alpha`` [rad] and road friction ``mu`` [-]; ``side`` +1 / -1 mirrors (module doc)."""
        return self.at_load(fz).forces(kappa, alpha, mu, side)

    def at_load(self, fz) -> LoadPoint:
        """The coefficients that depend on the load alone (4.E1-4.E30 without the slips), to
        evaluate many slips and frictions at one set of loads (a filter's sigma points)."""
        p = self.p
        fz = np.maximum(np.asarray(fz, float), 0.0)
        fz0p = p["LFZO"] * p["FNOMIN"]                                                 # (4.E1)
        dfz = (fz - fz0p) / fz0p                                                       # (4.E2a)
        dpi = (p["INFLPRES"] - p["NOMPRES"]) / p["NOMPRES"]                             # (4.E2b)
        per_mu = 1.0 / self.mu_test
        return LoadPoint(
            p=p, fz=fz, dfz=dfz,
            dx_per_mu=_mux(p, dfz, dpi, p["LMUX"] * per_mu) * fz,                      # (4.E12, 4.E13)
            kxk=(fz * (p["PKX1"] + p["PKX2"] * dfz) * np.exp(p["PKX3"] * dfz)
                 * (1.0 + p["PPX1"] * dpi + p["PPX2"] * dpi * dpi) * p["LKX"]),         # (4.E15)
            shx=(p["PHX1"] + p["PHX2"] * dfz) * p["LHX"],                               # (4.E17)
            ex0=(p["PEX1"] + p["PEX2"] * dfz + p["PEX3"] * dfz * dfz) * p["LEX"],       # (4.E14) without sgn
            svx_per_mu=fz * (p["PVX1"] + p["PVX2"] * dfz) * p["LVX"] * p["LMUX"] * per_mu,  # (4.E18)
            kya=(p["PKY1"] * fz0p * (1.0 + p["PPY1"] * dpi)
                 * np.sin(p["PKY4"] * np.arctan(fz / fz0p / (p["PKY2"] * (1.0 + p["PPY2"] * dpi))))
                 * p["LKY"]),                                                           # (4.E25)
            shy=(p["PHY1"] + p["PHY2"] * dfz) * p["LHY"],                               # (4.E27)
            muy_per_mu=((p["PDY1"] + p["PDY2"] * dfz) * (1.0 + p["PPY3"] * dpi + p["PPY4"] * dpi * dpi)
                        * p["LMUY"] * per_mu),                                          # (4.E23)
            ey0=(p["PEY1"] + p["PEY2"] * dfz) * p["LEY"],                               # (4.E24) without sgn
            svy_per_mu=fz * (p["PVY1"] + p["PVY2"] * dfz) * p["LVY"] * p["LMUY"] * per_mu,  # (4.E29)
            exa=np.minimum(p["REX1"] + p["REX2"] * dfz, 1.0),                           # (4.E56)
            eyk=np.minimum(p["REY1"] + p["REY2"] * dfz, 1.0),                           # (4.E64)
            shyk=p["RHY1"] + p["RHY2"] * dfz,                                           # (4.E65)
        )

    def peak_force(self, fz, mu) -> np.ndarray:
        """The pure-slip peak longitudinal force D_x = mu_x Fz [N] (4.E12, 4.E13)."""
        return self.at_load(fz).dx_per_mu * np.asarray(mu, float)

    def rolling_resistance_torque(self, fz) -> np.ndarray:
        """The rolling-resistance torque |My| ~ QSY1 Fz R0 [N m] (the constant term of 4.E69)."""
        return self.p["QSY1"] * np.maximum(fz, 0.0) * self.p["UNLOADED_RADIUS"]


@dataclass(frozen=True, eq=False)
class LoadPoint:
    """The load-dependent Magic Formula coefficients at loads ``fz`` [N] (any shape; friction
    enters as a factor: ``*_per_mu`` times mu); :meth:`forces` adds the slips and the friction."""

    p: Mapping[str, float]
    fz: np.ndarray
    dfz: np.ndarray
    dx_per_mu: np.ndarray
    kxk: np.ndarray
    shx: np.ndarray
    ex0: np.ndarray
    svx_per_mu: np.ndarray
    kya: np.ndarray
    shy: np.ndarray
    muy_per_mu: np.ndarray
    ey0: np.ndarray
    svy_per_mu: np.ndarray
    exa: np.ndarray
    eyk: np.ndarray
    shyk: np.ndarray

    def forces(self, kappa, alpha, mu, side=1.0) -> tuple[np.ndarray, np.ndarray]:
        """Combined-slip (Fx, Fy) [N] at slip ``kappa``, slip angle ``alpha`` [rad], friction
        ``mu``; broadcast against the loads (module doc for ``side``)."""
        p = self.p
        mu = np.asarray(mu, float)
        alpha = side * np.asarray(alpha, float)
        # pure longitudinal (4.E9-4.E18)
        cx = p["PCX1"] * p["LCX"]                                                   # (4.E11)
        dx = self.dx_per_mu * mu
        bx = self.kxk / (cx * dx + EPS)                                             # (4.E16)
        kappa_x = kappa + self.shx                                                  # (4.E10)
        ex = np.minimum(self.ex0 * (1.0 - p["PEX4"] * np.sign(kappa_x)), 1.0)       # (4.E14)
        fx0 = dx * np.sin(_shape(bx, cx, ex, kappa_x)) + self.svx_per_mu * mu       # (4.E9)
        fy0, muy = self._pure_lateral(alpha, mu)
        # combined (4.E50-4.E67)
        bxa = p["RBX1"] * np.cos(np.arctan(p["RBX2"] * kappa)) * p["LXAL"]          # (4.E54)
        gxa = _weight(bxa, p["RCX1"], self.exa, alpha, p["RHX1"])                   # (4.E51-4.E53)
        byk = p["RBY1"] * np.cos(np.arctan(p["RBY2"] * (alpha - p["RBY3"]))) * p["LYKA"]  # (4.E62)
        gyk = _weight(byk, p["RCY1"], self.eyk, kappa, self.shyk)                   # (4.E59-4.E61)
        dvyk = muy * self.fz * (p["RVY1"] + p["RVY2"] * self.dfz) * np.cos(np.arctan(p["RVY4"] * alpha))  # (4.E67)
        svyk = dvyk * np.sin(p["RVY5"] * np.arctan(p["RVY6"] * kappa)) * p["LVYKA"]  # (4.E66)
        return gxa * fx0, side * (gyk * fy0 + svyk)                                 # (4.E50, 4.E58)

    def lateral(self, alpha, mu, side=1.0) -> np.ndarray:
        """Fy [N] at zero longitudinal slip: :meth:`forces`' Fy at kappa = 0 (there G_yk = 1
        and S_Vyk = 0, so the pure-slip force is the combined one), at half its cost."""
        return side * self._pure_lateral(side * np.asarray(alpha, float), np.asarray(mu, float))[0]

    def _pure_lateral(self, alpha, mu):
        """Pure lateral force Fy0 [N] (4.E19-4.E30, gamma = 0) at the ISO slip angle ``alpha``
        already mirrored by ``side``, and the friction coefficient mu_y [-]."""
        p = self.p
        alpha_y = alpha + self.shy                                                  # (4.E20)
        cy = p["PCY1"] * p["LCY"]                                                   # (4.E21)
        muy = self.muy_per_mu * mu
        dy = muy * self.fz                                                          # (4.E22)
        ey = np.minimum(self.ey0 * (1.0 - p["PEY3"] * np.where(alpha_y < 0.0, -1.0, 1.0)), 1.0)  # (4.E24)
        by = self.kya / (cy * dy + EPS * np.where(dy < 0.0, -1.0, 1.0))             # (4.E26)
        return dy * np.sin(_shape(by, cy, ey, alpha_y)) + self.svy_per_mu * mu, muy  # (4.E19)


def wheel_sides(tyre_side: str) -> np.ndarray:
    """``side`` per wheel (4,), fl fr rl rr: +1 where the wheel is on the tyre file's TYRESIDE
    (``tyre_side``, LEFT or RIGHT), -1 where it is the mirror image."""
    file_left = tyre_side.upper() == "LEFT"
    return np.array([1.0 if (w in ("fl", "rl")) == file_left else -1.0 for w in ("fl", "fr", "rl", "rr")])


def _shape(b, c, e, x):
    """The Magic Formula's sine argument C atan(B x - E (B x - atan(B x))) (eq 6 without D)."""
    bx = b * x
    return c * np.arctan(bx - e * (bx - np.arctan(bx)))


def _mux(p, dfz, dpi, lmux):
    return (p["PDX1"] + p["PDX2"] * dfz) * (1.0 + p["PPX3"] * dpi + p["PPX4"] * dpi * dpi) * lmux  # (4.E13)


def _weight(b, c, e, slip, shift):
    """Combined-slip weighting G = cos(C atan(B s - E (B s - atan(B s)))) / G(shift)."""
    return np.cos(_shape(b, c, e, slip + shift)) / np.cos(_shape(b, c, e, shift))
