"""Zero-order Sugeno fuzzy systems of two inputs: built with simpful, evaluated from a rule surface.

A system is data (:class:`SugenoDesign`): each input is a Ruspini partition of three terms
over breakpoints p1 < p2 < p3 (memberships sum to 1 everywhere)::

    low  = trapezoid(0, 0, p1, p2)    mid = triangle(p1, p2, p3)    high = trapezoid(p2, p3, inf)

the output terms are crisp values, and the rule base is a complete 3 x 3 table (one rule per
pair of terms: "IF (A IS a_i) AND (B IS b_j) THEN (OUT IS c_ij)"), as the seeds print theirs.
Inference is simpful's ``Sugeno_inference`` with the product AND (the usual choice for
Sugeno systems) and weighted-average defuzzification. With Ruspini partitions, product AND
and a complete table the output is bilinear between neighbouring breakpoints, so
:class:`RuleSurface`, which tabulates simpful's output once on a grid through every breakpoint
and interpolates bilinearly, reproduces simpful exactly (tested) in about 10 us for four
wheels, where simpful takes about 0.4 ms a call on this project's CI machine: too slow for
several calls per 100 Hz tick. Outside the grid the inputs are clamped (flat beyond p3).
"""

from __future__ import annotations

import bisect
import contextlib
import functools
import io
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Partition:
    """An input of three terms (``terms``: low, mid, high names) over ``breakpoints``
    (p1 < p2 < p3), in the input's unit, on the universe [0, ``top``]."""

    name: str
    terms: tuple[str, str, str]
    breakpoints: tuple[float, float, float]
    top: float

    def __post_init__(self):
        p1, p2, p3 = self.breakpoints
        if not 0.0 <= p1 < p2 < p3 < self.top:
            raise ValueError(f"{self.name}: breakpoints must satisfy 0 <= p1 < p2 < p3 < {self.top}, "
                             f"got {self.breakpoints}")

    def memberships(self, x: float) -> tuple[float, float, float]:
        """Grades of the three terms at ``x`` (they sum to 1)."""
        p1, p2, p3 = self.breakpoints
        low = 1.0 if x <= p1 else max(0.0, (p2 - x) / (p2 - p1))
        high = 1.0 if x >= p3 else max(0.0, (x - p2) / (p3 - p2))
        return low, 1.0 - low - high, high

    def grid(self, per_segment: int) -> np.ndarray:
        """Grid points: 0, the breakpoints and ``per_segment`` - 1 points between neighbours."""
        knots = [0.0, *self.breakpoints] if self.breakpoints[0] > 0.0 else list(self.breakpoints)
        pts = [np.linspace(a, b, per_segment + 1)[:-1] for a, b in zip(knots[:-1], knots[1:])]
        return np.concatenate(pts + [np.array([knots[-1]])])


@dataclass(frozen=True)
class SugenoDesign:
    """A two-input zero-order Sugeno system: inputs, output name, crisp output terms
    (name -> value) and the rule table: ``table[i][j]`` is the output term of the rule
    "first input is its term i AND second input is its term j"."""

    inputs: tuple[Partition, Partition]
    output: str
    values: tuple[tuple[str, float], ...]
    table: tuple[tuple[str, str, str], tuple[str, str, str], tuple[str, str, str]]

    @property
    def rules(self) -> list[str]:
        """The table as simpful rule strings."""
        a, b = self.inputs
        return [f"IF ({a.name} IS {ta}) AND ({b.name} IS {tb}) THEN ({self.output} IS {self.table[i][j]})"
                for i, ta in enumerate(a.terms) for j, tb in enumerate(b.terms)]


def simpful_system(design: SugenoDesign):
    """The design as a simpful FuzzySystem (the reference inference)."""
    # Imported here: simpful imports matplotlib.pyplot and scipy.interpolate (1.5 s), which a
    # run without a fuzzy plug-in should not pay.
    from simpful import FuzzySet, FuzzySystem, LinguisticVariable, Trapezoidal_MF, Triangular_MF

    with contextlib.redirect_stdout(io.StringIO()):   # simpful prints the model type it detects
        fs = FuzzySystem(operators=["AND_PRODUCT"], show_banner=False)
        for part in design.inputs:
            p1, p2, p3 = part.breakpoints
            lo, mid, hi = part.terms
            sets = [FuzzySet(function=Trapezoidal_MF(0.0, 0.0, p1, p2), term=lo),
                    FuzzySet(function=Triangular_MF(p1, p2, p3), term=mid),
                    FuzzySet(function=Trapezoidal_MF(p2, p3, part.top, part.top), term=hi)]
            fs.add_linguistic_variable(part.name, LinguisticVariable(sets, universe_of_discourse=[0.0, part.top]))
        for term, value in design.values:
            fs.set_crisp_output_value(term, value)
        fs.add_rules(design.rules)
        return fs


def infer(fs, design: SugenoDesign, x: float, y: float) -> float:
    """One simpful inference of ``fs`` (built from ``design``) at inputs (x, y)."""
    a, b = design.inputs
    fs.set_variable(a.name, min(max(x, 0.0), a.top))
    fs.set_variable(b.name, min(max(y, 0.0), b.top))
    return float(fs.Sugeno_inference([design.output], ignore_warnings=True)[design.output])


class RuleSurface:
    """The output of a :class:`SugenoDesign` tabulated on a grid, interpolated bilinearly."""

    def __init__(self, design: SugenoDesign, per_segment: int = 2):
        self.design = design
        self.x, self.y = (p.grid(per_segment) for p in design.inputs)
        self.z = _tabulate(design, per_segment)

    def __call__(self, x, y: float):
        """The output at input ``x`` (a float or an array) and the scalar input ``y``, both
        clamped to the grid: linear in y between the two grid columns around it, then linear
        in x (bilinear interpolation, done as two 1-D ones: a few us)."""
        gy = self.y
        yc = min(max(float(y), gy[0]), gy[-1])
        j = min(max(bisect.bisect_right(gy, yc) - 1, 0), gy.size - 2)
        v = (yc - gy[j]) / (gy[j + 1] - gy[j])
        column = self.z[:, j] * (1.0 - v) + self.z[:, j + 1] * v
        return np.interp(x, self.x, column)     # np.interp clamps at the ends


@functools.lru_cache(maxsize=16)
def _tabulate(design: SugenoDesign, per_segment: int) -> np.ndarray:
    """simpful's output on the grid (cached: a design is tabulated once per process)."""
    fs = simpful_system(design)
    gx, gy = (p.grid(per_segment) for p in design.inputs)
    z = np.array([[infer(fs, design, x, y) for y in gy] for x in gx])
    z.flags.writeable = False
    return z
