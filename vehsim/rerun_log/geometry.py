"""Display geometry of the recordings: the car's drawn body box and wheels, the road patches'
triangles and mu colours, and the quaternions that pose them (vectorised over time).

All in metres; the chassis frame is x forward, y left, z up. The body box's size is
:func:`vehsim.model.body_box`, the box the MuJoCo model's body geom has too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vehsim.model import body_box

WHEELS = ("fl", "fr", "rl", "rr")

# Wheel colours reused in the 3D view and every per-wheel plot, so a wheel is
# recognisable across views.
WHEEL_COLOURS = {
    "fl": (228, 26, 28),
    "fr": (55, 126, 184),
    "rl": (77, 175, 74),
    "rr": (255, 127, 0),
}

# mu colour map: linear from MU_LOW (steel blue, ice) to MU_HIGH (asphalt grey), clipped outside
# [MU_LOW, MU_HIGH]. Both ends are dark, so the white lane lines, the yellow trajectory and the
# orange cones read on every mu.
MU_LOW, MU_HIGH = 0.1, 1.2
_MU_LOW_RGB = np.array([80.0, 118.0, 165.0])
_MU_HIGH_RGB = np.array([58.0, 58.0, 64.0])


@dataclass(frozen=True)
class CarGeometry:
    """Drawing geometry, all in the chassis frame (x forward, y left, z up), metres."""

    body_half_size: tuple[float, float, float]  # half extents of the body box
    body_center: tuple[float, float, float]  # box centre relative to the chassis origin (the CG)
    wheel_positions: np.ndarray  # (4, 3) wheel centres at design ride height, order fl, fr, rl, rr
    wheel_radius: float
    wheel_width: float


def car_geometry(plant_geometry, vehicle) -> CarGeometry:
    """The drawn car of ``vehicle`` with the wheel centres and radius of the plant's design
    geometry (:class:`vehsim.model.Geometry`)."""
    half, centre = body_box(vehicle)
    return CarGeometry(body_half_size=half, body_center=centre,
                       wheel_positions=plant_geometry.wheel_centres,
                       wheel_radius=plant_geometry.unloaded_radius,
                       wheel_width=vehicle.wheel.width)


def mu_colour(mu: float) -> tuple[int, int, int]:
    """RGB of a road patch: steel blue (mu <= MU_LOW) -> asphalt grey (mu >= MU_HIGH), linear."""
    s = float(np.clip((mu - MU_LOW) / (MU_HIGH - MU_LOW), 0.0, 1.0))
    rgb = (1.0 - s) * _MU_LOW_RGB + s * _MU_HIGH_RGB
    return tuple(int(round(c)) for c in rgb)  # type: ignore[return-value]


def quat_zyx(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Quaternions (n, 4) xyzw of R = Rz(yaw) Ry(pitch) Rx(roll), the chassis->world rotation."""
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    cy, sy = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    return np.column_stack(
        (
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        )
    )


def quat_axis(angle: np.ndarray, axis: int) -> np.ndarray:
    """Quaternions (n, 4) xyzw of a rotation by `angle` about a principal axis (0 x, 1 y, 2 z)."""
    q = np.zeros((angle.shape[0], 4))
    q[:, axis] = np.sin(0.5 * angle)
    q[:, 3] = np.cos(0.5 * angle)
    return q


def spin_angle(t: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Cumulative trapezoidal integral of omega over t [rad], wrapped to [0, 2 pi).

    Wrapping keeps the angle small so float32 quaternions stay exact for long runs.
    """
    theta = np.zeros_like(omega)
    if omega.shape[0] > 1:
        theta[1:] = np.cumsum(0.5 * (omega[1:] + omega[:-1]) * np.diff(t))
    return np.mod(theta, 2.0 * np.pi)


def triangulate(poly: np.ndarray) -> np.ndarray:
    """Ear-clipping triangulation of a simple polygon (N, 2) -> (N-2, 3) vertex indices.

    Patches may be concave (e.g. an L-shaped ice patch), so a fan is not enough.
    """
    n = poly.shape[0]
    x, y = poly[:, 0], poly[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    idx = list(range(n)) if area2 >= 0.0 else list(range(n - 1, -1, -1))  # make CCW

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    tris: list[tuple[int, int, int]] = []
    guard = 0
    while len(idx) > 3 and guard < 10 * n * n:
        guard += 1
        m = len(idx)
        for k in range(m):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % m]
            a, b, c = poly[i0], poly[i1], poly[i2]
            if cross(a, b, c) <= 1e-15:  # reflex or degenerate vertex: not an ear
                continue
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                p = poly[j]
                if cross(a, b, p) >= 0 and cross(b, c, p) >= 0 and cross(c, a, p) >= 0:
                    inside = True
                    break
            if not inside:
                tris.append((i0, i1, i2))
                del idx[k]
                break
        else:
            break  # self-intersecting / degenerate polygon: fan the remainder below
    # Remaining polygon (a triangle, or a degenerate rest) is fanned.
    for k in range(1, len(idx) - 1):
        tris.append((idx[0], idx[k], idx[k + 1]))
    return np.asarray(tris, dtype=np.uint32).reshape(-1, 3)


def wheel_spokes(radius: float, width: float, n_spokes: int = 5, n_rim: int = 32) -> list[np.ndarray]:
    """Rim circles and spokes in the wheel's x-z plane on both faces (y = +-w/2, just outside the tyre)."""
    strips: list[np.ndarray] = []
    phi = np.linspace(0.0, 2.0 * np.pi, n_rim + 1)
    r_rim = 0.7 * radius  # visible "hub cap" circle inside the tyre sidewall
    for y_face in (0.5 * width + 0.005, -0.5 * width - 0.005):
        strips.append(np.column_stack((r_rim * np.cos(phi), np.full_like(phi, y_face), r_rim * np.sin(phi))))
        for k in range(n_spokes):
            a = 2.0 * np.pi * k / n_spokes
            strips.append(np.array([[0.0, y_face, 0.0], [r_rim * np.cos(a), y_face, r_rim * np.sin(a)]]))
    return strips

