"""The review's cameras: a chase camera and a top-down camera that follow the car, and an
overview camera that frames the whole course, as pure functions of the run's pose channels.

Each camera is a Rerun ``Pinhole`` entity (``world/cameras/<name>``) with a pose per sample;
a 3D view that tracks a camera entity takes its pose and field of view as the eye
(``EyeControls3D(tracking_entity=...)``), so the framing is data in the recording: the same in
every viewer, and a test can read it back. Dragging in the view hands the eye to the user.

Camera frame: x right, y down, z forward (``ViewCoordinates.RDF``); world z up; metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

CAMERA_ROOT = "world/cameras"


@dataclass(frozen=True)
class CameraOptions:
    """How the cameras frame the car; lengths in car lengths where it says so."""
    chase_distance: float = 2.4       # eye to car, horizontal [car lengths]
    chase_height: float = 0.85        # eye above the ground [car lengths]
    chase_azimuth: float = math.radians(35.0)   # eye swung from straight behind to the car's left [rad]
    heading_lag: float = 0.5          # first-order lag of the chase heading behind the yaw angle [s]
    top_height: float = 3.6           # top-down eye above the ground [car lengths]
    fov_y: float = 0.75               # vertical field of view of the following cameras [rad]
    overview_fov_y: float = 0.6       # [rad]
    overview_aspect: float = 3.4      # width / height the overview is framed for (its view is about 3.5 : 1)
    overview_tilt: float = math.radians(12.0)   # overview's view direction from straight down [rad]


@dataclass(frozen=True)
class CameraTrack:
    """Eye positions (n, 3) [m] and camera->world rotations (n, 3, 3) (columns: camera x, y, z)."""
    positions: np.ndarray
    rotations: np.ndarray
    fov_y: float

    @property
    def forward(self) -> np.ndarray:
        return self.rotations[:, :, 2]


def look_at(eye: np.ndarray, target: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Camera->world rotations (n, 3, 3) of eyes (n, 3) looking at targets (n, 3), RDF frame."""
    fwd = target - eye
    fwd /= np.linalg.norm(fwd, axis=1, keepdims=True)
    right = np.cross(fwd, np.broadcast_to(np.asarray(up, dtype=float), fwd.shape))
    right /= np.linalg.norm(right, axis=1, keepdims=True)
    down = np.cross(fwd, right)
    return np.stack((right, down, fwd), axis=2)


def lagged_heading(t: np.ndarray, yaw: np.ndarray, tau: float) -> np.ndarray:
    """The yaw angle [rad] through a first-order lag of time constant ``tau`` [s] (causal, exact
    discretisation for any sample spacing), unwrapped first so a spin does not swing the camera
    the long way round."""
    psi = np.unwrap(yaw)
    out = np.empty_like(psi)
    if psi.size == 0:
        return out
    out[0] = psi[0]
    a = np.exp(-np.diff(t) / tau) if tau > 0 else np.zeros(max(psi.size - 1, 0))
    for k in range(1, psi.size):   # a few thousand samples: a plain loop is fast enough
        out[k] = a[k - 1] * out[k - 1] + (1.0 - a[k - 1]) * psi[k]
    return out


def chase_camera(t, x, y, ground, yaw, car_length: float, opts: CameraOptions = CameraOptions()) -> CameraTrack:
    """Behind the car and swung to its left by ``chase_azimuth``, following the lagged heading,
    looking at the car's centre 0.5 m above the ground (``ground``: road height under the car [m])."""
    heading = lagged_heading(t, yaw, opts.heading_lag) + math.pi - opts.chase_azimuth
    d = opts.chase_distance * car_length
    target = np.column_stack((x, y, ground + 0.5))
    eye = np.column_stack((x + d * np.cos(heading), y + d * np.sin(heading), ground + opts.chase_height * car_length))
    return CameraTrack(eye, look_at(eye, target), opts.fov_y)


def top_camera(x, y, ground, car_length: float, opts: CameraOptions = CameraOptions()) -> CameraTrack:
    """Straight above the car, world x to the right and world y up on the screen."""
    n = np.size(x)
    eye = np.column_stack((x, y, ground + opts.top_height * car_length))
    rot = np.tile(np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]), (n, 1, 1))
    return CameraTrack(eye, rot, opts.fov_y)


def overview_camera(points: np.ndarray, opts: CameraOptions = CameraOptions(), margin: float = 0.08) -> CameraTrack:
    """One static pose that frames all ``points`` (m, 2 or 3) [m] in a view of
    ``overview_aspect``: above their box's centre, looking down, tilted ``overview_tilt`` to +y
    so the course reads as a plan with a little depth; world x to the right."""
    pts = np.asarray(points, dtype=float)
    lo, hi = pts[:, :2].min(axis=0), pts[:, :2].max(axis=0)
    centre = 0.5 * (lo + hi)
    half_x, half_y = (0.5 + margin) * np.maximum(hi - lo, 10.0)
    tan_half = math.tan(0.5 * opts.overview_fov_y)
    dist = max(half_x / (tan_half * opts.overview_aspect), half_y / tan_half)
    target = np.array([[centre[0], centre[1], 0.0]])
    eye = target + dist * np.array([[0.0, -math.sin(opts.overview_tilt), math.cos(opts.overview_tilt)]])
    return CameraTrack(eye, look_at(eye, target, up=(0.0, 1.0, 0.0)), opts.overview_fov_y)


def projected_extent(track: CameraTrack, corners: np.ndarray, view_height_px: float) -> np.ndarray:
    """The largest side [px] of the screen box of ``corners`` (n, m, 3) world points per sample,
    in a view ``view_height_px`` high (the same pinhole the viewer uses: focal length =
    h / (2 tan(fov_y / 2)), whatever the view's width). Points behind the eye count as off
    screen (inf)."""
    rel = corners - track.positions[:, None, :]
    cam = np.einsum("nji,nmj->nmi", track.rotations, rel)      # world -> camera: R^T (p - eye)
    z = cam[..., 2]
    f = view_height_px / (2.0 * math.tan(0.5 * track.fov_y))
    with np.errstate(divide="ignore", invalid="ignore"):
        u, v = f * cam[..., 0] / z, f * cam[..., 1] / z
    size = np.maximum(np.ptp(u, axis=1), np.ptp(v, axis=1))
    return np.where((z > 0).all(axis=1), size, np.inf)


def rotation_quaternions(rot: np.ndarray) -> np.ndarray:
    """Quaternions (n, 4) xyzw of rotation matrices (n, 3, 3) (Shepperd's method, vectorised)."""
    m = rot
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    q = np.empty((m.shape[0], 4))
    cases = np.stack((tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]), axis=1).argmax(axis=1)
    for c in range(4):
        i = cases == c
        if not i.any():
            continue
        r = m[i]
        if c == 0:
            s = 2.0 * np.sqrt(1.0 + tr[i])
            q[i] = np.column_stack(((r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                                    (r[:, 1, 0] - r[:, 0, 1]) / s, 0.25 * s))
        elif c == 1:
            s = 2.0 * np.sqrt(1.0 + r[:, 0, 0] - r[:, 1, 1] - r[:, 2, 2])
            q[i] = np.column_stack((0.25 * s, (r[:, 0, 1] + r[:, 1, 0]) / s, (r[:, 0, 2] + r[:, 2, 0]) / s,
                                    (r[:, 2, 1] - r[:, 1, 2]) / s))
        elif c == 2:
            s = 2.0 * np.sqrt(1.0 + r[:, 1, 1] - r[:, 0, 0] - r[:, 2, 2])
            q[i] = np.column_stack(((r[:, 0, 1] + r[:, 1, 0]) / s, 0.25 * s, (r[:, 1, 2] + r[:, 2, 1]) / s,
                                    (r[:, 0, 2] - r[:, 2, 0]) / s))
        else:
            s = 2.0 * np.sqrt(1.0 + r[:, 2, 2] - r[:, 0, 0] - r[:, 1, 1])
            q[i] = np.column_stack(((r[:, 0, 2] + r[:, 2, 0]) / s, (r[:, 1, 2] + r[:, 2, 1]) / s, 0.25 * s,
                                    (r[:, 1, 0] - r[:, 0, 1]) / s))
    return q
