"""Friction-zone geometry for validation and display: polygon checks, ear clipping, half-plane
clipping, and the tiling of an extent into convex patches of constant mu (the viewer's ground
colours). Not physics: the kernel (:func:`vehsim.road.road_at`) is the one definition of mu.
"""

from __future__ import annotations

import math

import numpy as np

from .primitives import FrictionZone, RectZone, SplitZone, StepZone


def _signed_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _segments_cross(p1, p2, p3, p4) -> bool:
    """Closed segments p1p2 and p3p4 share a point."""

    def orient(a, b, c):
        v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        return 0 if abs(v) < 1e-12 else (1 if v > 0 else -1)

    def on(a, b, c):
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])

    o1, o2, o3, o4 = orient(p1, p2, p3), orient(p1, p2, p4), orient(p3, p4, p1), orient(p3, p4, p2)
    if o1 != o2 and o3 != o4:
        return True
    return (
        (o1 == 0 and on(p1, p2, p3)) or (o2 == 0 and on(p1, p2, p4))
        or (o3 == 0 and on(p3, p4, p1)) or (o4 == 0 and on(p3, p4, p2))
    )


def polygon_problem(v: np.ndarray) -> str | None:
    """Why v is not a simple polygon with area, or None."""
    n = len(v)
    if np.any(np.all(np.isclose(v, np.roll(v, -1, axis=0), atol=1e-12), axis=1)):
        return "consecutive vertices coincide"
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # adjacent edges share a vertex by construction
            if _segments_cross(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]):
                return f"edges {i} and {j} intersect"
    if abs(_signed_area(v)) < 1e-12:
        return "zero area"
    return None


def _triangulate(v: np.ndarray) -> list[np.ndarray]:
    """Ear clipping of a simple polygon into CCW triangles."""
    pts = [p for p in (v if _signed_area(v) > 0 else v[::-1])]
    tris = []
    while len(pts) > 3:
        n = len(pts)
        for i in range(n):
            a, b, c = pts[i - 1], pts[i], pts[(i + 1) % n]
            cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
            if abs(cross) < 1e-14:
                del pts[i]  # collinear vertex: drop it, the shape is unchanged
                break
            if cross < 0:
                continue  # reflex
            tri = np.array([a, b, c])
            if any(_inside_convex(tri, p) for p in pts if not any(p is q for q in (a, b, c))):
                continue
            tris.append(tri)
            del pts[i]
            break
        else:
            raise RuntimeError("ear clipping failed on a polygon that passed validation")
    tris.append(np.array(pts))
    return tris


def _inside_convex(tri: np.ndarray, p) -> bool:
    for i in range(3):
        a, b = tri[i], tri[(i + 1) % 3]
        if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) < 0:
            return False
    return True


def _clip(poly: np.ndarray | None, a: float, b: float, c: float) -> np.ndarray | None:
    """Sutherland-Hodgman clip of a convex polygon to the half-plane a x + b y <= c."""
    if poly is None:
        return None
    d = poly @ np.array([a, b]) - c
    out = []
    n = len(poly)
    for i in range(n):
        j = (i + 1) % n
        if d[i] <= 0.0:
            out.append(poly[i])
        if (d[i] < 0.0 < d[j]) or (d[j] < 0.0 < d[i]):
            out.append(poly[i] + d[i] / (d[i] - d[j]) * (poly[j] - poly[i]))
    if len(out) < 3:
        return None
    res = np.array(out)
    return res if abs(_signed_area(res)) > 1e-12 else None


def _zone_regions(zone: FrictionZone) -> list[tuple[list[tuple[float, float, float]], float]]:
    """The zone as convex regions (half-planes a x + b y <= c) with their mu."""
    if isinstance(zone, SplitZone):
        ch, sh = math.cos(zone.heading), math.sin(zone.heading)
        px, py = zone.point
        left = (sh, -ch, sh * px - ch * py)  # s = -sh (x - px) + ch (y - py) >= 0
        right = (-sh, ch, -sh * px + ch * py)
        return [([left], zone.left), ([right], zone.right)]
    if isinstance(zone, StepZone):
        hp = [(-1.0, 0.0, -zone.x0)]
        if not math.isinf(zone.x1):
            hp.append((1.0, 0.0, zone.x1))
        return [(hp, zone.mu)]
    if isinstance(zone, RectZone):
        hp = []
        for (a, b), c in (((-1.0, 0.0), -zone.x0), ((1.0, 0.0), zone.x1),
                          ((0.0, -1.0), -zone.y0), ((0.0, 1.0), zone.y1)):
            if not math.isinf(c):
                hp.append((a, b, c))
        return [(hp, zone.mu)]
    regions = []
    for t in _triangulate(np.array(zone.vertices, dtype=float)):
        hp = []
        for i in range(3):
            p, q = t[i], t[(i + 1) % 3]
            dx, dy = q[0] - p[0], q[1] - p[1]
            hp.append((dy, -dx, dy * p[0] - dx * p[1]))
        regions.append((hp, zone.mu))
    return regions

def tile(base_mu: float, zones, extent: tuple[float, float, float, float]) -> list[tuple[np.ndarray, float]]:
    """Convex CCW polygons (N, 2) [m] with their mu that tile ``extent`` = (x_min, x_max,
    y_min, y_max) [m] exactly: the base mu, then each zone in order (a later zone wins)."""
    x0, x1, y0, y1 = extent
    patches = [(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]), base_mu)]
    for zone in zones:
        new = []
        for poly, mu in patches:
            rest = [poly]
            for hps, zmu in _zone_regions(zone):
                left_over = []
                for r in rest:
                    inside: np.ndarray | None = r
                    for a, b, c in hps:
                        out = _clip(inside, -a, -b, -c)
                        if out is not None:
                            left_over.append(out)
                        inside = _clip(inside, a, b, c)
                        if inside is None:
                            break
                    if inside is not None:
                        new.append((inside, zmu))
                rest = left_over
            new += [(r, mu) for r in rest]
        patches = new
    return patches
