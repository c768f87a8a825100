"""The four Magic Formula parameter groups of the GA-RLS identification (seed 000 section 2.2).

Seed 000's table splits the model into pure longitudinal (11 parameters), pure lateral (22),
combined-slip longitudinal (6) and combined-slip lateral (14) groups, fitted one after the
other. The paper does not list the parameters; the choice here:

* ``fx`` (11, Fx0 of 4.E9-4.E18): PCX1, PDX1, PDX2, PEX1, PEX2, PEX4, PKX1, PKX2, PKX3, PHX1,
  PVX1 -- shape, peak and its load dependence, curvature (with the drive/brake asymmetry),
  slip stiffness and its load dependence, and the two shifts at nominal load. Left at the
  start value: PEX3 (quadratic load term of the curvature), PHX2, PVX2 (load terms of the
  shifts), PDX3 (camber), the pressure terms PPX*.
* ``fy`` (22, Fy0 of 4.E19-4.E30, MF 6.1/6.2): PCY1, PDY1-3, PEY1-5, PKY1-7, PHY1-2, PVY1-4.
  For an MF 5.2 start (FITTYP 5/6/21) PEY5, PKY5-7 do not exist and PHY3 (camber shift) joins:
  19 parameters.
* ``gxa`` (6, Gxa of 4.E51-4.E57): RBX1, RBX2, RCX1, REX1, REX2, RHX1 (RBX3, the MF 6.1
  camber term, left at the start value).
* ``gyk`` (14, Gyk and SVyk of 4.E59-4.E67): RBY1-3, RCY1, REY1-2, RHY1-2, RVY1-6 (RBY4, the
  MF 6.1 camber term, left at the start value).

Camber terms (:attr:`Group.camber`) are frozen at the start value when the data holds a single
camber: they are not identifiable from it (the report says so).

Bounds (eq 18) are physical ranges of each coefficient, wide enough for road tyres from dry
asphalt to snow (peak friction 0.05-3.5, slip stiffness 1-100 Fz, cornering stiffness
1-200 FNOMIN peaking at 0.2-30 FNOMIN, shape factors where the curve has a peak, shifts of a
few percent of slip). The load terms are relative to the start file's FNOMIN, which the fit
keeps: data measured around another nominal load need the wide PKY1 / PKY2 ranges (MFeval's
MF 5.2 file, FNOMIN 9417 N, has PKY2 = 17.8 in terms of the default start's 4000 N).
the GA searches all of it, so the start file need not be close. Every bundled and MFeval
reference file lies inside them (tests/test_validate_tyre_fit.py). Keys in :data:`SIGNED` take the
start value's sign: PKY1 (< 0 in ISO files, it sets the sign of Fy) and keys whose sign the
model cannot see (PDY1: D and B change sign together; RVY4 inside cos(atan()); RVY5 with
RVY6 in sin(RVY5 atan(RVY6 kappa))), so the search space has one copy of each curve. A start value
outside its bound widens the bound to include it.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Physical range of each fitted coefficient (eq 18); (lo, hi) of |value| for SIGNED keys.
BOUNDS: dict[str, tuple[float, float]] = {
    # pure longitudinal, 4.E9-4.E18
    "PCX1": (1.0, 2.5), "PDX1": (0.05, 3.5), "PDX2": (-1.0, 1.0), "PDX3": (-20.0, 20.0),
    "PEX1": (-10.0, 1.0), "PEX2": (-5.0, 5.0), "PEX3": (-5.0, 5.0), "PEX4": (-5.0, 5.0),
    "PKX1": (1.0, 100.0), "PKX2": (-50.0, 50.0), "PKX3": (-3.0, 3.0),
    "PHX1": (-0.03, 0.03), "PHX2": (-0.03, 0.03), "PVX1": (-0.3, 0.3), "PVX2": (-0.3, 0.3),
    # pure lateral, 4.E19-4.E30 (PKY1, PDY1: magnitudes, sign of the start)
    "PCY1": (0.8, 2.5), "PDY1": (0.05, 3.5), "PDY2": (-1.0, 1.0), "PDY3": (-20.0, 20.0),
    "PEY1": (-10.0, 1.0), "PEY2": (-5.0, 5.0), "PEY3": (-1.0, 1.0), "PEY4": (-50.0, 50.0),
    "PEY5": (-500.0, 500.0),
    "PKY1": (1.0, 200.0), "PKY2": (0.2, 30.0), "PKY3": (-5.0, 5.0), "PKY4": (1.0, 3.0),
    "PKY5": (-500.0, 500.0), "PKY6": (-10.0, 10.0), "PKY7": (-10.0, 10.0),
    "PHY1": (-0.03, 0.03), "PHY2": (-0.03, 0.03), "PHY3": (-1.0, 1.0),
    "PVY1": (-0.3, 0.3), "PVY2": (-0.3, 0.3), "PVY3": (-5.0, 5.0), "PVY4": (-5.0, 5.0),
    # combined longitudinal, 4.E51-4.E57
    "RBX1": (1.0, 100.0), "RBX2": (-100.0, 100.0), "RBX3": (-5000.0, 5000.0),
    "RCX1": (0.3, 2.5), "REX1": (-10.0, 1.0), "REX2": (-5.0, 5.0), "RHX1": (-0.1, 0.1),
    # combined lateral, 4.E59-4.E67
    "RBY1": (1.0, 100.0), "RBY2": (-100.0, 100.0), "RBY3": (-0.3, 0.3), "RBY4": (-5000.0, 5000.0),
    "RCY1": (0.3, 2.5), "REY1": (-10.0, 1.0), "REY2": (-5.0, 5.0),
    "RHY1": (-0.1, 0.1), "RHY2": (-0.1, 0.1),
    "RVY1": (-1.0, 1.0), "RVY2": (-1.0, 1.0), "RVY3": (-10.0, 10.0), "RVY4": (0.0, 200.0),
    "RVY5": (0.3, 3.0), "RVY6": (-100.0, 100.0),
}
SIGNED = frozenset({"PKY1", "PDY1", "RVY4", "RVY5"})

_MF6_ONLY = frozenset({"PEY5", "PKY5", "PKY6", "PKY7"})
_MF52_ONLY = frozenset({"PHY3"})


@dataclass(frozen=True)
class Group:
    """One parameter group: the .tir keys it frees, the force it fits and on which rows.

    ``rows``: ``"pure_x"`` (alpha ~ 0), ``"pure_y"`` (kappa ~ 0) or ``"combined"`` (both
    slips present); ``camber``: the keys among ``keys`` that act through camber only.
    """

    name: str
    title: str
    force: str
    rows: str
    keys: tuple[str, ...]
    camber: frozenset[str]
    equations: str

    def keys_for(self, fittyp: int) -> tuple[str, ...]:
        """The keys of this group in the Magic Formula version of ``fittyp``."""
        is52 = fittyp in (5, 6, 21)
        drop = _MF6_ONLY if is52 else _MF52_ONLY
        return tuple(k for k in self.keys if k not in drop)


GROUPS: tuple[Group, ...] = (
    Group("fx", "pure longitudinal", "Fx", "pure_x",
          ("PCX1", "PDX1", "PDX2", "PEX1", "PEX2", "PEX4", "PKX1", "PKX2", "PKX3", "PHX1", "PVX1"),
          frozenset(), "4.E9-4.E18"),
    Group("fy", "pure lateral", "Fy", "pure_y",
          ("PCY1", "PDY1", "PDY2", "PDY3", "PEY1", "PEY2", "PEY3", "PEY4", "PEY5",
           "PKY1", "PKY2", "PKY3", "PKY4", "PKY5", "PKY6", "PKY7",
           "PHY1", "PHY2", "PHY3", "PVY1", "PVY2", "PVY3", "PVY4"),
          frozenset({"PDY3", "PEY4", "PEY5", "PKY3", "PKY5", "PKY6", "PKY7", "PHY3", "PVY3", "PVY4"}),
          "4.E19-4.E30"),
    Group("gxa", "combined longitudinal", "Fx", "combined",
          ("RBX1", "RBX2", "RCX1", "REX1", "REX2", "RHX1"), frozenset(), "4.E50-4.E57"),
    Group("gyk", "combined lateral", "Fy", "combined",
          ("RBY1", "RBY2", "RBY3", "RCY1", "REY1", "REY2", "RHY1", "RHY2",
           "RVY1", "RVY2", "RVY3", "RVY4", "RVY5", "RVY6"),
          frozenset({"RVY3"}), "4.E58-4.E67"),
)
GROUP_NAMES: tuple[str, ...] = tuple(g.name for g in GROUPS)


def bounds(key: str, start: float) -> tuple[float, float]:
    """Search range (eq 18) of ``key`` given its start value: :data:`BOUNDS`, signed keys on
    the side of the start's sign, widened to include ``start``."""
    lo, hi = BOUNDS[key]
    if key in SIGNED:
        lo, hi = (lo, hi) if start >= 0.0 else (-hi, -lo)
    return min(lo, start), max(hi, start)
