"""Low-poly meshes of the review: a car body with wheel arches and a glass house, proportioned
from the vehicle file, and a traffic cone. Pure functions returning flat-shaded triangle
meshes (every triangle has its own three vertices, so each face has one normal).

Chassis frame (x forward, y left, z up), metres, origin at the CG.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehsim.rerun_log.geometry import triangulate

BODY_COLOUR = (196, 32, 38)
GLASS_COLOUR = (38, 48, 62)


@dataclass(frozen=True)
class Mesh:
    """Flat-shaded triangles: positions (3t, 3), normals (3t, 3), colours (3t, 3) uint8."""
    positions: np.ndarray
    normals: np.ndarray
    colours: np.ndarray

    @staticmethod
    def join(*meshes: Mesh) -> Mesh:
        return Mesh(*(np.concatenate([getattr(m, f) for m in meshes]) for f in ("positions", "normals", "colours")))

    @property
    def triangles(self) -> np.ndarray:
        return np.arange(self.positions.shape[0], dtype=np.uint32).reshape(-1, 3)


def _flat(tris: np.ndarray, colour) -> Mesh:
    """Mesh of triangles (t, 3, 3) with one normal per face."""
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    colours = np.tile(np.asarray(colour, dtype=np.uint8), (tris.shape[0] * 3, 1))
    return Mesh(tris.reshape(-1, 3), np.repeat(n, 3, axis=0), colours)


def extrude_side_profile(profile_xz: np.ndarray, half_width: float, colour) -> Mesh:
    """A solid from a side-view polygon (m, 2) in (x, z), counter-clockwise seen from +y,
    extruded from y = -half_width to +half_width: two side faces and the band around."""
    p = np.asarray(profile_xz, dtype=float)
    area2 = float(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(np.roll(p[:, 0], -1), p[:, 1]))
    if area2 < 0:       # make it counter-clockwise in (x, z)
        p = p[::-1]
    tri = triangulate(p)
    left = np.column_stack((p[:, 0], np.full(len(p), half_width), p[:, 1]))
    right = left * [1.0, -1.0, 1.0]
    # seen from +y (the left side) a counter-clockwise (x, z) polygon faces -y: flip that face
    faces = [left[tri][:, ::-1], right[tri]]
    q = np.roll(np.arange(len(p)), -1)
    quads_a = np.stack((left, right, right[q]), axis=1)
    quads_b = np.stack((left, right[q], left[q]), axis=1)
    return _flat(np.concatenate(faces + [quads_a, quads_b]), colour)


def _arch(x_c: float, z_c: float, radius: float, n: int = 7) -> np.ndarray:
    """Points of a wheel arch over a wheel at (x_c, z_c), front to rear (decreasing x)."""
    a = np.linspace(0.0, math.pi, n)
    return np.column_stack((x_c + radius * np.cos(a), z_c + radius * np.sin(a)))


def car_body(length: float, width: float, height: float, wheel_x: tuple[float, float],
             wheel_z: float, wheel_radius: float, ground_z: float, centre_x: float = 0.0) -> Mesh:
    """A saloon-like body: lower body with wheel arches over the front and rear axles
    (``wheel_x``: front, rear axle x; ``wheel_z``: wheel-centre height), glass house on top.
    The sides sit inside the tyres' outer faces only where the arches are, so the wheels show."""
    xf, xr = centre_x + 0.5 * length, centre_x - 0.5 * length
    z0 = ground_z + 0.16                 # sill: ground clearance
    zb = ground_z + 0.52 * height        # belt line
    zr = ground_z + height               # roof
    arch_r = wheel_radius + 0.06
    zc = max(wheel_z, z0 + 0.02)
    front, rear = wheel_x
    # counter-clockwise in (x, z): along the sill forward, up the nose, back over the bonnet
    lower = np.vstack((
        [[xr + 0.05 * length, z0]],
        _arch(rear, zc, arch_r)[::-1],         # rear arch, rear to front
        _arch(front, zc, arch_r)[::-1],        # front arch
        [[xf - 0.04 * length, z0], [xf, z0 + 0.12], [xf, zb - 0.12], [xf - 0.08 * length, zb],
         [xr + 0.02 * length, zb], [xr, zb - 0.08], [xr, z0 + 0.1]],
    ))
    house = np.array([[xf - 0.30 * length, zb], [xf - 0.50 * length, zr], [xr + 0.30 * length, zr],
                      [xr + 0.10 * length, zb]])
    return Mesh.join(extrude_side_profile(lower, 0.5 * width, BODY_COLOUR),
                     extrude_side_profile(house, 0.42 * width, GLASS_COLOUR))


def cone(radius: float, height: float = 0.5, n: int = 10) -> Mesh:
    """A traffic cone standing on z = 0: orange, a white band between 45 and 70 % of its height,
    on a square black base plate."""
    def frustum(z0, z1, r0, r1, colour):
        a = np.linspace(0.0, 2.0 * math.pi, n + 1)
        p0 = np.column_stack((r0 * np.cos(a), r0 * np.sin(a), np.full(n + 1, z0)))
        p1 = np.column_stack((r1 * np.cos(a), r1 * np.sin(a), np.full(n + 1, z1)))
        tris = np.concatenate((np.stack((p0[:-1], p0[1:], p1[1:]), axis=1),
                               np.stack((p0[:-1], p1[1:], p1[:-1]), axis=1)))
        return _flat(tris, colour)

    def r_at(z):
        return radius * (1.0 - 0.85 * z / height)

    orange, white = (255, 110, 0), (240, 240, 240)
    b = 1.25 * radius
    plate = _flat(np.array([[[-b, -b, 0.02], [b, -b, 0.02], [b, b, 0.02]], [[-b, -b, 0.02], [b, b, 0.02], [-b, b, 0.02]]]),
                  (30, 30, 30))
    bands = [(0.02, 0.45, orange), (0.45, 0.70, white), (0.70, 1.0, orange)]
    return Mesh.join(plate, *(frustum(a * height, c * height, r_at(a * height), r_at(c * height), col)
                              for a, c, col in bands))
