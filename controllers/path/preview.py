"""The reference an MPC previews on a path, as pure functions: the car's station on the path and
the path's heading and lateral position over the horizon, in a local frame.

Eq 14 of seed 003 tracks eta = [psi, Y] (heading and the world lateral position y_g). World Y
is the lateral error only while the path runs along world x (the seed's DLC); on a path that
turns (a circle, a course not aligned with x) it is ill-posed. Here each MPC step uses a
**local frame**: origin at the path point nearest the car (station s0), x along the path's
tangent there, y to its left. In it:

    car:        X = 0,  Y = e (the signed lateral offset, + left of the path),
                psi_l = psi - theta(s0)   (theta the path heading, wrapped to (-pi, pi])
    reference:  at the stations s_i = s0 + vx T i (i = 1 .. Np: the car's predicted advance),
                Y_ref,i = -sin theta0 (x(s_i) - x0) + cos theta0 (y(s_i) - y0)
                psi_ref,i = theta(s_i) - theta(s0)                                      (R1)

so eta - eta_ref is the lateral and heading error against the path (exactly at i = 0, to
second order in the heading error ahead), whatever the path's direction in the world. The
path is a polyline (N, 2); its heading at the vertices is the central difference (exact on
a uniformly sampled circle), linear in between; beyond the ends it runs straight on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class PathTable:
    """A path's vertices (N, 2) [m], stations (N,) [m] and heading (N,) [rad, unwrapped]."""

    points: np.ndarray
    stations: np.ndarray
    heading: np.ndarray

    @classmethod
    def from_points(cls, path: np.ndarray) -> PathTable:
        """The table of a polyline (N >= 2, repeated points dropped)."""
        p = np.asarray(path, dtype=float)
        keep = np.concatenate([[True], np.hypot(*np.diff(p, axis=0).T) > 1e-9])
        p = p[keep]
        if len(p) < 2:
            raise ValueError("a reference path needs at least two distinct points")
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
        d = np.gradient(p, s, axis=0)
        return cls(p, s, np.unwrap(np.arctan2(d[:, 1], d[:, 0])))


def nearest_station(table: PathTable, x: float, y: float, hint: int | None = None,
                    back: int = 20, ahead: int = 400) -> tuple[float, int]:
    """(station [m], segment index) of the path point nearest (x, y): the whole path without a
    ``hint``, else the segments from ``hint - back`` to ``hint + ahead`` (a car moves on)."""
    p = table.points
    lo, hi = (0, len(p) - 1) if hint is None else (max(hint - back, 0), min(hint + ahead, len(p) - 1))
    a, ab = p[lo:hi], p[lo + 1:hi + 1] - p[lo:hi]
    l2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
    u = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / l2, 0.0, 1.0)
    d2 = (a[:, 0] + u * ab[:, 0] - x) ** 2 + (a[:, 1] + u * ab[:, 1] - y) ** 2
    k = int(np.argmin(d2))
    return float(table.stations[lo + k] + u[k] * math.sqrt(l2[k])), lo + k


def sample(table: PathTable, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, heading) of the path at stations ``s`` (n,) [m]; straight on beyond the ends."""
    st, p, th = table.stations, table.points, table.heading
    s = np.asarray(s, dtype=float)
    x, y, h = np.interp(s, st, p[:, 0]), np.interp(s, st, p[:, 1]), np.interp(s, st, th)
    for end, sign in ((-1, 1.0), (0, -1.0)):
        beyond = (s - st[end]) * sign > 0.0
        if np.any(beyond):
            ds = s[beyond] - st[end]
            x[beyond] = p[end, 0] + math.cos(th[end]) * ds
            y[beyond] = p[end, 1] + math.sin(th[end]) * ds
    return x, y, h


def wrap(angle):
    """Angle(s) [rad] wrapped to (-pi, pi]."""
    return np.arctan2(np.sin(angle), np.cos(angle))


def local_pose(table: PathTable, s0: float, x: float, y: float, psi: float) -> tuple[float, float, float]:
    """(X, Y, psi_l) of the car (world x, y [m], heading psi [rad]) in the local frame at ``s0``
    (eq R1's car): X along the tangent (0 at the nearest point), Y the signed offset."""
    x0, y0, th0 = (float(v[0]) for v in sample(table, np.array([s0])))
    c, s = math.cos(th0), math.sin(th0)
    dx, dy = x - x0, y - y0
    return c * dx + s * dy, -s * dx + c * dy, float(wrap(psi - th0))


def local_reference(table: PathTable, s0: float, stations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq R1's reference (psi_ref (n,) [rad], Y_ref (n,) [m]) at ``stations`` in the local frame at ``s0``."""
    x0, y0, th0 = (float(v[0]) for v in sample(table, np.array([s0])))
    x, y, h = sample(table, stations)
    return h - th0, -math.sin(th0) * (x - x0) + math.cos(th0) * (y - y0)


def horizon_stations(s0: float, speed: float, step: float, horizon: int) -> np.ndarray:
    """The stations s0 + v T i, i = 1 .. Np [m] the car is predicted to reach."""
    return s0 + max(speed, 0.0) * step * np.arange(1, horizon + 1)
