"""The road's numba kernel: "mu and z at (x, y)" from three packed float64 arrays.

:func:`pack` writes the arrays from the primitives, :func:`road_at` reads them; the layout
below is the contract between the two. The plant calls ``road_at`` per tyre contact point
every step from its own ``@njit`` code.
"""

from __future__ import annotations

import math

import numpy as np

from vehsim.jitcache import numba  # numba, with the kernel cache keyed to this source
from .primitives import Grade, RectZone, SineBumps, SplitZone, StepZone

# --- kernel array layout ------------------------------------------------------------
# friction (2D, FW columns):
#   row 0                   [base_mu, n_zones, 0...]
#   rows 1..n_zones          [kind, a, b, c, d, e, f, g]  (see _Z_* below)
#   rows after the zones     polygon vertices [x, y, 0...], referenced by the polygon rows
# height (1D): [n_components, then n_components blocks of HB floats: kind, params...]
# profile (2D): sampled ISO 8608 tracks, one per row, zero padded to the longest.
FW = 8
HB = 10

_Z_SPLIT = 1  # [1, mu_left, mu_right, px, py, cos h, sin h, 0]
_Z_STEP = 2  # [2, mu, x0, x1, 0, 0, 0, 0]
_Z_RECT = 3  # [3, mu, x0, x1, y0, y1, 0, 0]
_Z_POLY = 4  # [4, mu, first_vertex_row, n_vertices, xmin, xmax, ymin, ymax]

_H_GRADE = 1  # [1, dz/ds, cos h, sin h, px, py, s_start, transition, everywhere]
_H_SINE = 2  # [2, amplitude, 2 pi / wavelength, x_start, x_end, side, y_center, edge]
_H_ISO = 3  # [3, row_right, row_left, n_samples, x_start, dx, y_right, y_left, identical]

SIDES = {"both": 0, "left": 1, "right": -1}  # sine_bumps side -> kernel sign


# --- kernel ---------------------------------------------------------------------------
# road_at is one function on purpose: passing or aliasing an array in numba costs an
# atomic incref/decref pair (~10 ns each here), so helpers take scalars only.
@numba.njit(cache=True, inline="always")
def _smoothstep(t):
    """C1 step 0 -> 1 over t in [0, 1]; returns (s, ds/dt)."""
    if t <= 0.0:
        return 0.0, 0.0
    if t >= 1.0:
        return 1.0, 0.0
    return t * t * (3.0 - 2.0 * t), 6.0 * t * (1.0 - t)


@numba.njit(cache=True)
def road_at(friction, height, profile, x, y):
    """Road at world point (x, y) [m].

    Arguments are ``Road.kernel_args`` (float64 arrays, 2D/1D/2D) and the point.
    Returns ``(z [m], dz/dx [-], dz/dy [-], mu [-])``.  No allocation; callable from
    other ``@numba.njit`` functions.
    """
    # Height: sum of the components.
    z = 0.0
    zx = 0.0
    zy = 0.0
    for c in range(int(height[0])):
        b = 1 + c * HB
        k = int(height[b])
        if k == _H_GRADE:
            g, ch, sh = height[b + 1], height[b + 2], height[b + 3]
            s = (x - height[b + 4]) * ch + (y - height[b + 5]) * sh
            if height[b + 8] != 0.0:
                zc, ds = g * s, g
            else:
                # Flat before s_start, parabolic vertical curve over the transition, then grade.
                u = s - height[b + 6]
                L = height[b + 7]
                if u <= 0.0:
                    zc, ds = 0.0, 0.0
                elif u < L:
                    zc, ds = 0.5 * g * u * u / L, g * u / L
                else:
                    zc, ds = g * (u - 0.5 * L), g
            z += zc
            zx += ds * ch
            zy += ds * sh
        elif k == _H_SINE:
            if height[b + 3] < x < height[b + 4]:
                a, kw = height[b + 1], height[b + 2]
                ph = kw * (x - height[b + 3])
                zb = a * (1.0 - math.cos(ph))
                zbx = a * kw * math.sin(ph)
                side = height[b + 5]
                w, wy = 1.0, 0.0
                if side != 0.0:
                    edge = height[b + 7]
                    w, wt = _smoothstep(side * (y - height[b + 6]) / edge + 0.5)
                    wy = side * wt / edge
                z += w * zb
                zx += w * zbx
                zy += wy * zb
        elif k == _H_ISO:
            # Linear interpolation of the sampled tracks; zero outside the samples.
            u = (x - height[b + 4]) / height[b + 5]
            if 0.0 < u < height[b + 3] - 1.0:
                i = int(u)
                fr = u - i
                r = int(height[b + 1])
                zr0, dzr = profile[r, i], profile[r, i + 1] - profile[r, i]
                zr, sr = zr0 + fr * dzr, dzr / height[b + 5]
                if height[b + 8] != 0.0:
                    z += zr
                    zx += sr
                else:
                    l = int(height[b + 2])
                    zl0, dzl = profile[l, i], profile[l, i + 1] - profile[l, i]
                    zl, sl = zl0 + fr * dzl, dzl / height[b + 5]
                    yr, yl = height[b + 6], height[b + 7]
                    t, tt = _smoothstep((y - yr) / (yl - yr))
                    # cos^2 + sin^2 = 1 keeps the variance (and PSD) of two independent tracks.
                    th = 0.5 * math.pi * t
                    cth, sth = math.cos(th), math.sin(th)
                    z += cth * zr + sth * zl
                    zx += cth * sr + sth * sl
                    zy += 0.5 * math.pi * tt / (yl - yr) * (cth * zl - sth * zr)
    # Friction: later zones win, so scan from the last and return at the first hit
    # (an early return, not a break: a break defeats numba's refcount pruning).
    for i in range(int(friction[0, 1]), 0, -1):
        k = int(friction[i, 0])
        if k == _Z_SPLIT:
            # Side of the directed line: cross product of its direction and (p - point).
            s = (y - friction[i, 4]) * friction[i, 5] - (x - friction[i, 3]) * friction[i, 6]
            return z, zx, zy, (friction[i, 1] if s > 0.0 else friction[i, 2])
        elif k == _Z_STEP:
            if friction[i, 2] <= x < friction[i, 3]:
                return z, zx, zy, friction[i, 1]
        elif k == _Z_RECT:
            if friction[i, 2] <= x < friction[i, 3] and friction[i, 4] <= y < friction[i, 5]:
                return z, zx, zy, friction[i, 1]
        elif k == _Z_POLY:
            if friction[i, 4] <= x <= friction[i, 5] and friction[i, 6] <= y <= friction[i, 7]:
                # Even-odd crossing test over the polygon's vertex rows.
                first = int(friction[i, 2])
                last = first + int(friction[i, 3]) - 1
                inside = False
                j = last
                for v in range(first, last + 1):
                    yi, yj = friction[v, 1], friction[j, 1]
                    if (yi > y) != (yj > y):
                        if x < friction[j, 0] + (y - yj) * (friction[v, 0] - friction[j, 0]) / (yi - yj):
                            inside = not inside
                    j = v
                if inside:
                    return z, zx, zy, friction[i, 1]
    return z, zx, zy, friction[0, 0]


@numba.njit(cache=True)
def _query_many(friction, height, profile, xs, ys, out):
    """Fill out[:, i] = road_at(xs[i], ys[i]) for flat float64 arrays."""
    for i in range(xs.size):
        z, zx, zy, mu = road_at(friction, height, profile, xs[i], ys[i])
        out[0, i] = z
        out[1, i] = zx
        out[2, i] = zy
        out[3, i] = mu


# --- packing ----------------------------------------------------------------------------
def pack(base_mu: float, zones, heights) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kernel arrays (friction (R, FW), height (1 + HB n,), profile (T, N)) float64,
    read-only, of a road: ``base_mu`` [-], friction ``zones`` and ``heights`` components
    (see the layout comment above)."""
    arrays = (_pack_friction(base_mu, zones), *_pack_height(heights))
    for a in arrays:
        a.setflags(write=False)
    return arrays


def _pack_friction(base_mu: float, zones) -> np.ndarray:
    zone_rows: list[list[float]] = []
    vertex_rows: list[list[float]] = []
    first_vertex = 1 + len(zones)
    for z in zones:
        if isinstance(z, SplitZone):
            row = [_Z_SPLIT, z.left, z.right, z.point[0], z.point[1], math.cos(z.heading), math.sin(z.heading)]
        elif isinstance(z, StepZone):
            row = [_Z_STEP, z.mu, z.x0, z.x1]
        elif isinstance(z, RectZone):
            row = [_Z_RECT, z.mu, z.x0, z.x1, z.y0, z.y1]
        else:
            v = np.array(z.vertices)
            row = [_Z_POLY, z.mu, first_vertex + len(vertex_rows), len(v),
                   v[:, 0].min(), v[:, 0].max(), v[:, 1].min(), v[:, 1].max()]
            vertex_rows += [[px, py] for px, py in z.vertices]
        zone_rows.append(row)
    friction = np.zeros((1 + len(zone_rows) + len(vertex_rows), FW))
    friction[0, :2] = base_mu, len(zones)
    for i, row in enumerate(zone_rows + vertex_rows, start=1):
        friction[i, : len(row)] = row
    return friction


def _pack_height(heights) -> tuple[np.ndarray, np.ndarray]:
    height = np.zeros(1 + HB * len(heights))
    height[0] = len(heights)
    tracks: list[np.ndarray] = []
    for c, comp in enumerate(heights):
        b = 1 + c * HB
        if isinstance(comp, Grade):
            everywhere = comp.start is None
            blk = [_H_GRADE, comp.grade, math.cos(comp.heading), math.sin(comp.heading), *comp.point,
                   0.0 if everywhere else comp.start, comp.transition, 1.0 if everywhere else 0.0]
        elif isinstance(comp, SineBumps):
            blk = [_H_SINE, comp.amplitude, 2 * math.pi / comp.wavelength, comp.x_start, comp.x_end,
                   SIDES[comp.side], comp.y_center, comp.edge]
        else:
            s = comp.samples()
            row_r = len(tracks)
            tracks += list(s)
            row_l = len(tracks) - 1
            half = 0.5 * comp.track_width
            blk = [_H_ISO, row_r, row_l, s.shape[1], comp.start, comp.resolution,
                   comp.y_center - half, comp.y_center + half, 1.0 if comp.tracks == "identical" else 0.0]
        height[b: b + len(blk)] = blk

    profile = np.zeros((max(1, len(tracks)), max([2] + [len(s) for s in tracks])))
    for i, s in enumerate(tracks):
        profile[i, : len(s)] = s
    return height, profile
