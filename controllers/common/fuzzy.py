"""Zero-order Sugeno fuzzy systems of two inputs: built with simpful, evaluated from a rule surface.

A system is data (:class:`SugenoDesign`): each input is a Ruspini partition of N >= 2 terms
over breakpoints p1 < ... < pN on the universe [``bottom``, ``top``] (memberships sum to 1
everywhere): the first and the last term are shoulders, the others triangles::

    term 1 = trapezoid(bottom, bottom, p1, p2)       term k = triangle(p(k-1), pk, p(k+1))
    term N = trapezoid(p(N-1), pN, top, top)

(with three terms on [0, top]: low / mid / high, as seed 001's speed estimator uses them;
:meth:`Partition.symmetric` makes the seven terms NB NM NS ZE PS PM PB of a PD-type
controller on [-top, top]). The output terms are crisp values, and the rule base is a complete
table (one rule per pair of terms: "IF (A IS a_i) AND (B IS b_j) THEN (OUT IS c_ij)"), as the
seeds print theirs. Inference is simpful's ``Sugeno_inference`` with the product AND (the usual
choice for Sugeno systems) and weighted-average defuzzification. With Ruspini partitions,
product AND and a complete table the output is bilinear between neighbouring breakpoints (the
weights mu_i(x) mu_j(y) sum to 1 and are each linear in x and in y there), so
:class:`RuleSurface`, which tabulates simpful's output once on a grid through every breakpoint
and interpolates bilinearly, reproduces simpful exactly (tested) in a few us, where simpful
takes about 0.4 ms a call (3 x 3 rules) on this project's CI machine: too slow for several calls
per 100 Hz tick. Outside the grid the inputs are clamped (flat beyond the outer breakpoints).
"""

from __future__ import annotations

import contextlib
import functools
import io
from dataclasses import dataclass

import numpy as np

from controllers.common.grid import cell

#: The seven terms of a PD-type fuzzy controller's inputs and output, negative big to positive big.
SEVEN_TERMS = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")


@dataclass(frozen=True)
class Partition:
    """An input of N terms (``terms``, in increasing order) over ``breakpoints`` (p1 < ... < pN:
    the peak of each term), in the input's unit, on the universe [``bottom``, ``top``]
    (bottom <= p1, pN < top)."""

    name: str
    terms: tuple[str, ...]
    breakpoints: tuple[float, ...]
    top: float
    bottom: float = 0.0

    def __post_init__(self):
        p = self.breakpoints
        if len(self.terms) != len(p) or len(p) < 2:
            raise ValueError(f"{self.name}: need one breakpoint per term and at least two terms, "
                             f"got terms {self.terms} and breakpoints {p}")
        if not (self.bottom <= p[0] and all(a < b for a, b in zip(p[:-1], p[1:])) and p[-1] < self.top):
            n = len(p)
            raise ValueError(f"{self.name}: breakpoints must satisfy {self.bottom} <= p1 < ... < p{n} < "
                             f"{self.top}, got {p}")

    @classmethod
    def symmetric(cls, name: str, terms: tuple[str, ...] = SEVEN_TERMS, peak: float = 1.0,
                  top: float = 2.0) -> Partition:
        """Odd terms evenly spread over [-peak, peak] (peaks -peak, ..., 0, ..., peak), shoulders
        out to the universe [-top, top]: the normalised input of a PD-type controller."""
        if len(terms) % 2 == 0 or not 0.0 < peak < top:
            raise ValueError(f"{name}: need an odd number of terms and 0 < peak < top")
        m = len(terms) // 2     # k / m * peak: exactly odd (IEEE division is sign-symmetric)
        return cls(name, tuple(terms), tuple(k / m * peak for k in range(-m, m + 1)), top, -top)

    def memberships(self, x: float) -> tuple[float, ...]:
        """Grades of the terms at ``x`` (they sum to 1; at most two are non-zero)."""
        k, k1, right = cell(self.breakpoints, float(x))     # p[k] <= x <= p[k+1], clamped
        grades = [0.0] * len(self.breakpoints)
        grades[k], grades[k1] = 1.0 - right, right
        return tuple(grades)

    def grid(self, per_segment: int) -> np.ndarray:
        """Grid points: ``bottom``, the breakpoints and ``per_segment`` - 1 points between
        neighbours."""
        p = list(self.breakpoints)
        knots = [self.bottom, *p] if p[0] > self.bottom else p
        pts = [np.linspace(a, b, per_segment + 1)[:-1] for a, b in zip(knots[:-1], knots[1:])]
        return np.concatenate(pts + [np.array([knots[-1]])])

    def fuzzy_sets(self):
        """The terms as simpful FuzzySets (shoulders at both ends, triangles between)."""
        from simpful import FuzzySet, Trapezoidal_MF, Triangular_MF

        p, n = self.breakpoints, len(self.breakpoints)
        sets = [FuzzySet(function=Trapezoidal_MF(self.bottom, self.bottom, p[0], p[1]), term=self.terms[0])]
        sets += [FuzzySet(function=Triangular_MF(p[k - 1], p[k], p[k + 1]), term=self.terms[k])
                 for k in range(1, n - 1)]
        sets.append(FuzzySet(function=Trapezoidal_MF(p[n - 2], p[n - 1], self.top, self.top), term=self.terms[-1]))
        return sets


@dataclass(frozen=True)
class SugenoDesign:
    """A two-input zero-order Sugeno system: inputs, output name, crisp output terms
    (name -> value) and the rule table: ``table[i][j]`` is the output term of the rule
    "first input is its term i AND second input is its term j" (complete: every pair)."""

    inputs: tuple[Partition, Partition]
    output: str
    values: tuple[tuple[str, float], ...]
    table: tuple[tuple[str, ...], ...]

    def __post_init__(self):
        a, b = self.inputs
        known = {name for name, _ in self.values}
        if len(self.table) != len(a.terms) or any(len(row) != len(b.terms) for row in self.table):
            raise ValueError(f"{self.output}: the rule table must be {len(a.terms)} x {len(b.terms)} "
                             f"({a.name} terms x {b.name} terms)")
        unknown = {c for row in self.table for c in row} - known
        if unknown:
            raise ValueError(f"{self.output}: rule outputs {sorted(unknown)} have no crisp value")

    @property
    def rules(self) -> list[str]:
        """The table as simpful rule strings."""
        a, b = self.inputs
        return [f"IF ({a.name} IS {ta}) AND ({b.name} IS {tb}) THEN ({self.output} IS {self.table[i][j]})"
                for i, ta in enumerate(a.terms) for j, tb in enumerate(b.terms)]

    def value_table(self) -> np.ndarray:
        """The rule table as crisp output values (rows: first input's terms)."""
        v = dict(self.values)
        return np.array([[v[c] for c in row] for row in self.table])


def simpful_system(design: SugenoDesign):
    """The design as a simpful FuzzySystem (the reference inference)."""
    # Imported here: simpful imports matplotlib.pyplot and scipy.interpolate (1.5 s), which a
    # run without a fuzzy plug-in should not pay.
    from simpful import FuzzySystem, LinguisticVariable

    with contextlib.redirect_stdout(io.StringIO()):   # simpful prints the model type it detects
        fs = FuzzySystem(operators=["AND_PRODUCT"], show_banner=False)
        for part in design.inputs:
            fs.add_linguistic_variable(part.name, LinguisticVariable(
                part.fuzzy_sets(), universe_of_discourse=[part.bottom, part.top]))
        for term, value in design.values:
            fs.set_crisp_output_value(term, value)
        fs.add_rules(design.rules)
        return fs


def infer(fs, design: SugenoDesign, x: float, y: float) -> float:
    """One simpful inference of ``fs`` (built from ``design``) at inputs (x, y)."""
    a, b = design.inputs
    fs.set_variable(a.name, min(max(x, a.bottom), a.top))
    fs.set_variable(b.name, min(max(y, b.bottom), b.top))
    return float(fs.Sugeno_inference([design.output], ignore_warnings=True)[design.output])


class RuleSurface:
    """The output of a :class:`SugenoDesign` tabulated on a grid, interpolated bilinearly."""

    def __init__(self, design: SugenoDesign, per_segment: int = 2):
        self.design = design
        self.x, self.y = (p.grid(per_segment) for p in design.inputs)
        self.z = _tabulate(design, per_segment)
        # Python lists for the scalar path: indexing them costs a tenth of numpy's element access
        self._xl, self._yl, self._zl = self.x.tolist(), self.y.tolist(), self.z.tolist()

    def __call__(self, x, y: float):
        """The output at input ``x`` (a float or an array) and the scalar input ``y``, both
        clamped to the grid: linear in y between the two grid columns around it, then linear
        in x (bilinear interpolation, done as two 1-D ones: a few us)."""
        j, j1, v = cell(self._yl, float(y))
        column = self.z[:, j] * (1.0 - v) + self.z[:, j1] * v
        return np.interp(x, self.x, column)     # np.interp clamps at the ends

    def scalar(self, x: float, y: float) -> float:
        """The output at one point (x, y), clamped to the grid: the bilinear interpolation of
        :meth:`__call__` without arrays (about 1 us)."""
        i, i1, u = cell(self._xl, float(x))
        j, j1, v = cell(self._yl, float(y))
        lo, hi = self._zl[i], self._zl[i1]
        return (lo[j] * (1.0 - v) + lo[j1] * v) * (1.0 - u) + (hi[j] * (1.0 - v) + hi[j1] * v) * u

    def pairs(self, x, y) -> np.ndarray:
        """The output at the points (x[k], y[k]) (sequences of one length, e.g. four wheels),
        each as :meth:`scalar` (a loop: for a handful of points faster than array code)."""
        xs, ys = np.asarray(x, float).tolist(), np.asarray(y, float).tolist()
        return np.array([self.scalar(a, b) for a, b in zip(xs, ys)])



@functools.lru_cache(maxsize=16)
def _tabulate(design: SugenoDesign, per_segment: int) -> np.ndarray:
    """simpful's output on the grid (cached: a design is tabulated once per process)."""
    fs = simpful_system(design)
    gx, gy = (p.grid(per_segment) for p in design.inputs)
    z = np.array([[infer(fs, design, x, y) for y in gy] for x in gx])
    z.flags.writeable = False
    return z
