"""ISO 3888-1 double lane change and ISO 3888-2 obstacle avoidance: cone layouts and cone hits.

Track frame: x along the approach direction from the entry of section 1, y to the left, the
centre of the entry lane (section 1) at y = 0. ``x0, y0`` place the track in the world (the
track is never rotated: the approach runs along world +x). Lengths in m.

Sections (lengths fixed, widths from the vehicle width W; the lane change is to the left
unless ``to_left=False``, which mirrors the track about y = 0):

ISO 3888-1 (severe lane change, Table 1): 15 / 30 / 25 / 25 / 15 m, total 110 m;
  section 1 width 1.1 W + 0.25, section 3 width 1.2 W + 0.25, section 5 width 1.3 W + 0.25;
  lane offset 3.5 m. ASSUMPTION (the standard's figure was not available to check): the
  3.5 m is taken between the right-hand cone lines of sections 1 and 3 (the side-lane shift
  of about one lane width), and sections 1 and 5 share their right-hand cone line.
  (Project Chrono's ISO 3888 demo instead puts the right line of section 3 at 3.5 m from the
  centre of section 1; pass ``lane_offset`` to change the value, not the rule.)

ISO 3888-2 (obstacle avoidance, clause 4.1, Table 1, total 61 m): 12 / 13.5 / 11 / 12.5 /
  12 m; widths 1.1 W + 0.25, W + 1, max(1.3 W + 0.25, 3); lane offset 1 m: the right-hand cone
  line of section 3 lies 1 m to the left of the left-hand cone line of section 1 (so it is
  offset by the section-1 width + 1 m from the right-hand line of section 1); sections 1
  and 5 share their right-hand cone line.

Cones (ISO 3888-2 clause 4.2: "the track limits shall be tangential to the base circles of
the cones"): each cone is a circle of ``cone_radius`` whose centre sits ``cone_radius``
outside the lane boundary. ASSUMPTION: cones evenly spaced along each gate side, both ends
included, at most ``cone_spacing`` apart (the standard's Figure 3 cone stations were not
available to check). Neither part, as implemented here, needs the vehicle length.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

LEFT, RIGHT = 1, -1


@dataclass(frozen=True)
class Gate:
    """A coned section: ``x_start`` and ``length`` along the track, ``width`` between the cone
    lines (lane boundaries), ``y_centre`` of the lane, in world coordinates [m]."""
    section: int
    x_start: float
    length: float
    width: float
    y_centre: float

    @property
    def x_end(self) -> float:
        return self.x_start + self.length

    @property
    def y_left(self) -> float:
        return self.y_centre + 0.5 * self.width

    @property
    def y_right(self) -> float:
        return self.y_centre - 0.5 * self.width


@dataclass(frozen=True)
class Footprint:
    """Body rectangle in plan view: overall ``length`` and ``width`` [m] and ``cg_to_front``,
    the distance from the CG to the front of the body [m] (the rectangle's centre lies
    ``cg_to_front - length / 2`` ahead of the CG; the CG is on the centre line)."""
    length: float
    width: float
    cg_to_front: float

    def __post_init__(self):
        if self.length <= 0 or self.width <= 0 or not 0 <= self.cg_to_front <= self.length:
            raise ValueError(f"footprint needs length > 0, width > 0, 0 <= cg_to_front <= length;"
                             f" got {self}")

    @classmethod
    def of_body(cls, length: float, width: float) -> "Footprint":
        """The drawn body box (``vehicle.body``) centred on the CG: the vehicle files give no
        CG-to-front overhang, so the box is centred (ASSUMPTION)."""
        return cls(length, width, 0.5 * length)

    @property
    def centre_ahead_of_cg(self) -> float:
        return self.cg_to_front - 0.5 * self.length


@dataclass(frozen=True)
class ConeHit:
    """First touch of one cone: its index in ``TrackLayout.cones``, section, side (+1 left,
    -1 right), position [m] and the time [s] and sample index of first contact."""
    cone: int
    section: int
    side: int
    x: float
    y: float
    t: float
    sample: int


@dataclass(frozen=True, eq=False)
class TrackLayout:
    """A cone track: its sections, gates, cones and a reference centre line.

    ``cones`` (N, 2) world x, y of the cone centres; ``cone_section`` and ``cone_side``
    (N,) name the gate (section number) and side (+1 left, -1 right) of each cone.
    """
    standard: str
    vehicle_width: float
    x0: float
    section_lengths: tuple[float, ...]
    gates: tuple[Gate, ...]
    cones: np.ndarray
    cone_section: np.ndarray
    cone_side: np.ndarray
    cone_radius: float

    @property
    def length(self) -> float:
        return float(sum(self.section_lengths))

    @property
    def x_end(self) -> float:
        return self.x0 + self.length

    def gate(self, section: int) -> Gate:
        return next(g for g in self.gates if g.section == section)

    def centreline(self, s) -> np.ndarray:
        """Reference y [m] at track station s = x - x0 [m] (any shape).

        The lane centres of the gates, joined across the open sections by half-cosine
        transitions (continuous slope, zero slope at the gates); constant before the first and
        after the last gate. A path for a path-following driver, not part of the standard.
        """
        x = self.x0 + np.asarray(s, dtype=float)
        y = np.full(x.shape, self.gates[0].y_centre)
        for a, b in zip(self.gates[:-1], self.gates[1:]):
            u = np.clip((x - a.x_end) / (b.x_start - a.x_end), 0.0, 1.0)
            y = np.where(x >= a.x_end, a.y_centre + (b.y_centre - a.y_centre)
                         * 0.5 * (1.0 - np.cos(np.pi * u)), y)
        return y

    def reference_path(self, ds: float = 0.25, lead_in: float = 50.0,
                       run_out: float = 50.0) -> np.ndarray:
        """The centre line as an (N, 2) world polyline from ``lead_in`` m before the track to
        ``run_out`` m after it, every ``ds`` m of station."""
        s = np.arange(-lead_in, self.length + run_out + 0.5 * ds, ds)
        return np.stack([self.x0 + s, self.centreline(s)], axis=1)

    def shaped_path(self, footprint: Footprint, *, margin: float = 0.1, ds: float = 0.5,
                    lead_in: float = 50.0, run_out: float = 50.0,
                    smoothing: float = 2.0) -> np.ndarray:
        """A driveable reference path through the gates, as an (N, 2) world polyline [m].

        The CG lateral position y(s) that minimises the integral of curvature^2 +
        ``smoothing``^2 x (d curvature/ds)^2 (``smoothing`` [m]: a longer transition, i.e. a
        slower steering rate), subject to the body rectangle staying ``margin`` [m] inside
        every gate's lane boundaries (plus the cone radius at the gate ends). The body is the
        ``footprint`` along the path tangent at the CG (small-angle: lateral offset of a body
        point d ahead of the CG = y + d y'), checked at its front, CG and rear, with each gate
        lengthened by the cone radius and the corners' shift along x at 0.25 rad heading. Straight on
        the entry lane's centre for ``lead_in`` - 20 m, heading along x from 30 m after the
        exit. A quadratic programme (OSQP); raises ValueError when the gates leave no room.
        Not part of the standard: a path for a path-following test driver.
        """
        return np.stack(_shaped_path(self, footprint, margin, ds, lead_in, run_out, smoothing),
                        axis=1)

    def cone_hits(self, t, x, y, yaw, footprint: Footprint) -> list[ConeHit]:
        """Cones touched by the body rectangle along the trajectory (see ``cone_hits``)."""
        idx, times, samples = cone_hits(self.cones, t, x, y, yaw, footprint, self.cone_radius)
        return [ConeHit(int(i), int(self.cone_section[i]), int(self.cone_side[i]),
                        float(self.cones[i, 0]), float(self.cones[i, 1]), float(ti), int(k))
                for i, ti, k in zip(idx, times, samples)]

    def passed(self, t, x, y, yaw, footprint: Footprint) -> bool:
        """A clean run: no cone touched (ISO 3888: a run with a displaced cone is invalid)."""
        return not self.cone_hits(t, x, y, yaw, footprint)

    def as_metrics(self, hits: list[ConeHit]) -> dict[str, dict]:
        return {"cone_hits": {"value": float(len(hits)), "unit": "-"},
                "first_cone_hit_time": {"value": float(hits[0].t) if hits else float("nan"),
                                        "unit": "s"}}


def _shaped_path(lay: TrackLayout, foot: Footprint, margin: float, ds: float, lead_in: float,
                 run_out: float, smoothing: float) -> tuple[np.ndarray, np.ndarray]:
    """World (x, y) of ``TrackLayout.shaped_path`` (see there)."""
    from scipy import sparse            # qpsolvers and scipy.sparse: only for a shaped path
    from qpsolvers import solve_qp

    s = np.arange(-lead_in, lay.length + run_out + 0.5 * ds, ds)
    n = s.size
    eye = sparse.eye(n, format="csr")
    d1 = (eye[1:] - eye[:-1]) / ds
    d2 = (d1[1:] - d1[:-1]) / ds                     # curvature (small slope)
    d3 = (d2[1:] - d2[:-1]) / ds
    cost = (d2.T @ d2 + smoothing ** 2 * (d3.T @ d3)) * ds
    rows, lo, hi = [], [], []
    half = 0.5 * foot.width + margin
    # a body corner lies up to width/2 x sin(heading) ahead of or behind its tangent-line
    # station: extend each gate by that (heading <= 0.25 rad) plus the cone radius
    reach = lay.cone_radius + 0.5 * foot.width * math.sin(0.25)
    ahead = (foot.cg_to_front, 0.0, foot.cg_to_front - foot.length)   # front, CG, rear [m]
    for k in range(1, n - 1):
        for d in ahead:
            for g in lay.gates:                       # the body point d ahead of the CG
                a, b = g.x_start - lay.x0 - reach, g.x_end - lay.x0 + reach
                if a <= s[k] + d <= b:
                    row = np.zeros(n)
                    row[k] += 1.0
                    row[k + 1] += 0.5 * d / ds
                    row[k - 1] -= 0.5 * d / ds
                    rows.append(row)
                    lo.append(g.y_right + half)
                    hi.append(g.y_left - half)
    if any(l_ > h_ + 1e-9 for l_, h_ in zip(lo, hi)):
        raise ValueError(f"{lay.standard}: a gate is narrower than the body width "
                         f"{foot.width} m + 2 x margin {margin} m (largest margin "
                         f"{max_path_margin(lay, foot.width):.4g} m)")
    hi = [max(l_, h_) for l_, h_ in zip(lo, hi)]      # margin at its largest, to rounding
    g_mat = sparse.csr_matrix(np.vstack(rows))
    # fixed straight approach on the entry lane's centre; heading along x after the run-out
    fixed = s <= -max(lead_in - 20.0, 0.0)
    level = np.nonzero(s[1:] >= lay.length + 30.0)[0]
    a_eq = sparse.vstack([eye[np.nonzero(fixed)[0]], d1[level]], format="csr")
    b_eq = np.concatenate([np.full(np.count_nonzero(fixed), lay.gates[0].y_centre),
                           np.zeros(level.size)])
    with warnings.catch_warnings():     # osqp 1.x announces a change of a default we do not use
        warnings.simplefilter("ignore", PendingDeprecationWarning)
        y = solve_qp(sparse.csc_matrix(cost), np.zeros(n),
                     sparse.vstack([g_mat, -g_mat], format="csc"),
                     np.concatenate([hi, -np.asarray(lo)]), sparse.csc_matrix(a_eq), b_eq,
                     solver="osqp", eps_abs=1e-7, eps_rel=1e-7, max_iter=200000)
    if y is None:
        raise ValueError(f"{lay.standard}: no path keeps the body {margin} m inside the gates")
    return lay.x0 + s, y


def max_path_margin(lay: TrackLayout, body_width: float) -> float:
    """The largest ``shaped_path`` margin [m] for a body ``body_width`` wide: half the
    narrowest gate's width minus the body width (the body + 2 x margin must fit every gate)."""
    return 0.5 * (min(g.width for g in lay.gates) - body_width)


def _layout(standard: str, vehicle_width: float, lengths: tuple[float, ...],
            widths: dict[int, float], right_lines: dict[int, float], *, x0: float, y0: float,
            to_left: bool, cone_radius: float, cone_spacing: float) -> TrackLayout:
    """Build a layout from section lengths, gate widths and gate right-hand cone lines (track
    frame, for a lane change to the left)."""
    if vehicle_width <= 0:
        raise ValueError(f"vehicle width must be > 0 m; got {vehicle_width}")
    if cone_radius <= 0 or cone_spacing <= 0:
        raise ValueError(f"cone_radius and cone_spacing must be > 0; got {cone_radius}, "
                         f"{cone_spacing}")
    mirror = 1.0 if to_left else -1.0
    starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    gates, cones, sec, side = [], [], [], []
    for k in sorted(widths):
        w, yr = widths[k], right_lines[k]
        g = Gate(k, x0 + float(starts[k - 1]), lengths[k - 1], w, y0 + mirror * (yr + 0.5 * w))
        gates.append(g)
        n = max(2, math.ceil(g.length / cone_spacing) + 1)
        xs = np.linspace(g.x_start, g.x_end, n)
        for s_ in (LEFT, RIGHT):
            offset = s_ * (0.5 * w + cone_radius)          # cone centre outside the boundary
            cones += [(xi, g.y_centre + offset) for xi in xs]
            sec += [k] * n
            side += [s_] * n                            # world side (+1 left)
    return TrackLayout(standard, float(vehicle_width), float(x0), tuple(map(float, lengths)),
                       tuple(gates), np.asarray(cones, dtype=float), np.asarray(sec),
                       np.asarray(side), float(cone_radius))


def iso3888_1(vehicle_width: float, *, lane_offset: float = 3.5, x0: float = 0.0,
              y0: float = 0.0, to_left: bool = True, cone_radius: float = 0.1,
              cone_spacing: float = 5.0) -> TrackLayout:
    """ISO 3888-1 double lane change track for a vehicle of width W [m] (see module notes)."""
    w1, w3, w5 = (1.1 * vehicle_width + 0.25, 1.2 * vehicle_width + 0.25,
                  1.3 * vehicle_width + 0.25)
    r1 = -0.5 * w1
    return _layout("ISO 3888-1", vehicle_width, (15.0, 30.0, 25.0, 25.0, 15.0),
                   {1: w1, 3: w3, 5: w5}, {1: r1, 3: r1 + lane_offset, 5: r1},
                   x0=x0, y0=y0, to_left=to_left, cone_radius=cone_radius,
                   cone_spacing=cone_spacing)


def iso3888_2(vehicle_width: float, *, lane_offset: float = 1.0, x0: float = 0.0,
              y0: float = 0.0, to_left: bool = True, cone_radius: float = 0.1,
              cone_spacing: float = 3.0) -> TrackLayout:
    """ISO 3888-2 obstacle avoidance track for a vehicle of width W [m] (Table 1, 61 m)."""
    w1, w3, w5 = (1.1 * vehicle_width + 0.25, vehicle_width + 1.0,
                  max(1.3 * vehicle_width + 0.25, 3.0))
    r1 = -0.5 * w1
    return _layout("ISO 3888-2", vehicle_width, (12.0, 13.5, 11.0, 12.5, 12.0),
                   {1: w1, 3: w3, 5: w5}, {1: r1, 3: r1 + w1 + lane_offset, 5: r1},
                   x0=x0, y0=y0, to_left=to_left, cone_radius=cone_radius,
                   cone_spacing=cone_spacing)


def cone_hits(cones: np.ndarray, t, x, y, yaw, footprint: Footprint,
              cone_radius: float = 0.1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which cones the body rectangle touches, and when first.

    Each cone is a circle of ``cone_radius`` at ``cones`` (N, 2) [m]; the body is the
    ``footprint`` rectangle at each sample's CG (x, y) [m] and yaw [rad]. A cone is touched
    when its centre is within ``cone_radius`` of the rectangle (closest-point test in the body
    frame). Returns (cone indices, first-contact times [s], sample indices), sorted by time.
    Contacts between samples are not interpolated: at 1 kHz and 30 m/s the body moves 3 cm
    per sample.
    """
    cones = np.asarray(cones, dtype=float).reshape(-1, 2)
    t, x, y, yaw = (np.asarray(a, dtype=float) for a in (t, x, y, yaw))
    hx, hy = 0.5 * footprint.length, 0.5 * footprint.width
    c, s = np.cos(yaw), np.sin(yaw)
    cx = x + footprint.centre_ahead_of_cg * c           # rectangle centre, world
    cy = y + footprint.centre_ahead_of_cg * s
    reach = math.hypot(hx, hy) + cone_radius
    found = []
    for i, (px, py) in enumerate(cones):
        near = np.nonzero((np.abs(cx - px) <= reach) & (np.abs(cy - py) <= reach))[0]
        if near.size == 0:
            continue
        dx, dy = px - cx[near], py - cy[near]
        u = c[near] * dx + s[near] * dy                 # cone centre in the body frame
        v = -s[near] * dx + c[near] * dy
        ex = np.maximum(np.abs(u) - hx, 0.0)
        ey = np.maximum(np.abs(v) - hy, 0.0)
        touch = np.nonzero(ex * ex + ey * ey <= cone_radius * cone_radius)[0]
        if touch.size:
            k = int(near[touch[0]])
            found.append((t[k], i, k))
    found.sort()
    return (np.array([f[1] for f in found], dtype=int), np.array([f[0] for f in found]),
            np.array([f[2] for f in found], dtype=int))


@dataclass(frozen=True)
class SpeedSearch:
    """Result of ``highest_passing_speed``: ``speed`` in the unit of the search's arguments
    (NaN if even the lowest speed fails), and every speed tried with its outcome, in order."""
    speed: float
    tried: tuple[tuple[float, bool], ...]

    @property
    def speed_kmh(self) -> float:
        """``speed`` in km/h for a search run in m/s."""
        return self.speed * 3.6


def highest_passing_speed(run: Callable[[float], bool], v_low: float, v_high: float,
                          resolution: float = 0.5 / 3.6) -> SpeedSearch:
    """Highest entry speed in [v_low, v_high] at which ``run(speed) -> passed`` passes.

    ISO 3888-2 asks for the highest entry speed that gives a clean run; here found by
    bisection, assuming pass below / fail above a single threshold, to within ``resolution``
    (the returned speed passed; speed + resolution is at or above a failing speed). Any
    speed unit, the same for all arguments (the default resolution is 0.5 km/h in m/s;
    ``speed_search`` bisects in km/h).
    """
    if not 0 < v_low < v_high or resolution <= 0:
        raise ValueError(f"need 0 < v_low < v_high and resolution > 0; got {v_low}, {v_high}, "
                         f"{resolution}")
    tried = []

    def ok(v: float) -> bool:
        r = bool(run(v))
        tried.append((float(v), r))
        return r

    if not ok(v_low):
        return SpeedSearch(float("nan"), tuple(tried))
    if ok(v_high):
        return SpeedSearch(float(v_high), tuple(tried))
    lo, hi = v_low, v_high
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return SpeedSearch(float(lo), tuple(tried))
