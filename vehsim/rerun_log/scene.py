"""The 3D scene of a recording: the road coloured by mu, the cone course (cones, lane lines,
cones marked red from the time they are hit), the trajectory on the ground, the car (body mesh,
wheels that steer, spin and travel, tyre-force arrows coloured by utilisation) and the cameras.

World frame: right-handed, z up, metres. Sizes given in UI points (negative radii) stay
readable at every zoom: the course and trajectory lines, cone markers, the car marker.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr

from vehsim.rerun_log.camera import CAMERA_ROOT, CameraTrack, rotation_quaternions
from vehsim.rerun_log.geometry import (
    WHEEL_COLOURS,
    WHEELS,
    CarGeometry,
    mu_colour,
    quat_axis,
    quat_zyx,
    spin_angle,
    triangulate,
    wheel_spokes,
)
from vehsim.rerun_log.shapes import Mesh, car_body, cone
from vehsim.rerun_log.stream import time_column

# Tyre force arrows: 1 m of arrow per 2.5 kN of horizontal force (a cornering wheel: about 1 m).
FORCE_ARROW_SCALE = 1.0 / 2500.0  # m/N
# Patches are stacked 1 mm apart (first patch lowest) so overlapping patches do not z-fight.
PATCH_Z_STEP = 1e-3  # m
TRAJECTORY_COLOUR = (255, 214, 0)
LANE_COLOUR = (245, 245, 245)
CONE_COLOUR = (255, 110, 0)
HIT_COLOUR = (255, 30, 60)
CONE_HEIGHT = 0.5  # m, drawn


@dataclass(frozen=True)
class Course:
    """What the scene draws of a cone course: cone centres (m, 2) [m], their base radius [m],
    lane boundary lines [(k, 2) world x-y polylines], hits as (cone index, time [s])."""
    cones: np.ndarray
    cone_radius: float = 0.1
    lanes: tuple[np.ndarray, ...] = ()
    hits: tuple[tuple[int, float], ...] = ()


def utilisation_colours(fx: np.ndarray, fy: np.ndarray, fz: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """RGB (n, 3) uint8 of the friction used, |F_xy| / (mu Fz): green below 0.5, through yellow
    at 0.75, red at 1 and beyond (a wheel in the air is grey)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.hypot(fx, fy) / (mu * fz)
    s = np.clip((u - 0.5) / 0.5, 0.0, 1.0)
    rgb = np.column_stack((np.clip(2.0 * s, 0.0, 1.0) * 255, np.clip(2.0 - 2.0 * s, 0.0, 1.0) * 220, np.full_like(s, 40)))
    rgb[~np.isfinite(u) | (fz <= 0)] = (140, 140, 140)
    return rgb.astype(np.uint8)


def log_road(rec: rr.RecordingStream, patches: Sequence[tuple[np.ndarray, float]], root: str = "world/road") -> None:
    """Each friction patch as a flat mesh coloured by mu, outlined and labelled with its mu."""
    for i, (poly, mu) in enumerate(patches):
        z = PATCH_Z_STEP * i
        verts = np.column_stack((poly, np.full(poly.shape[0], z)))
        rec.log(f"{root}/patch_{i}", rr.Mesh3D(vertex_positions=verts, triangle_indices=triangulate(poly),
                                                vertex_normals=np.tile([0.0, 0.0, 1.0], (poly.shape[0], 1)),
                                                albedo_factor=(*mu_colour(mu), 255)), static=True, strict=True)
        rec.log(f"{root}/patch_{i}/outline",
                rr.LineStrips3D([np.vstack((verts, verts[:1])) + [0.0, 0.0, 0.5 * PATCH_Z_STEP]], colors=(20, 20, 20),
                                radii=-1.0, labels=f"mu = {mu:.2f}", show_labels=True), static=True, strict=True)


def log_course(rec: rr.RecordingStream, course: Course, t0: float,
               root: str = "world/course") -> None:
    """Cones as cone meshes (instanced) with a marker of fixed screen size, lane lines, and the
    hit cones: a red marker labelled with the hit's time, from that time on."""
    pts = np.column_stack((course.cones, np.zeros(len(course.cones))))
    mesh = cone(course.cone_radius * 1.6, CONE_HEIGHT)
    rec.log(f"{root}/cones", _mesh(mesh), rr.InstancePoses3D(translations=pts), static=True, strict=True)
    rec.log(f"{root}/cone_markers", rr.Points3D(pts + [0.0, 0.0, CONE_HEIGHT], radii=-2.0, colors=CONE_COLOUR),
            static=True, strict=True)
    if course.lanes:
        rec.log(f"{root}/lanes", rr.LineStrips3D([np.column_stack((ln, np.full(len(ln), 0.01))) for ln in course.lanes],
                                                 colors=LANE_COLOUR, radii=-1.2), static=True, strict=True)
    hits = sorted(course.hits, key=lambda h: h[1])
    rec.log(f"{root}/hit", rr.Points3D.from_fields(colors=HIT_COLOUR, radii=-5.0, show_labels=True), static=True,
            strict=True)
    # latest-at: from each hit on, every cone hit so far; nothing before the first
    times = np.array([t0] + [h[1] for h in hits])
    positions = [pts[idx] + [0.0, 0.0, CONE_HEIGHT] for idx, _ in hits]
    cumulative = [np.zeros((0, 3))] + [np.array(positions[: k + 1]) for k in range(len(hits))]
    labels = [[]] + [[f"cone {i} hit {t:.2f} s" for i, t in hits[: k + 1]] for k in range(len(hits))]
    rec.send_columns(f"{root}/hit", indexes=[time_column(times)],
                     columns=rr.Points3D.columns(positions=np.concatenate(cumulative),
                                                 labels=[lab for row in labels for lab in row]).partition(
                         [len(c) for c in cumulative]), strict=True)


def log_trajectory(rec: rr.RecordingStream, ch: Mapping[str, np.ndarray], ground: np.ndarray,
                   entity: str = "world/trajectory", colour=TRAJECTORY_COLOUR, label: str | None = None) -> None:
    """The path of the CG drawn on the ground (2 cm up), fixed screen width."""
    rec.log(entity, rr.LineStrips3D([np.column_stack((ch["x"], ch["y"], ground + 0.02))], colors=colour, radii=-1.5,
                                    labels=label), static=True, strict=True)


def log_paths(rec: rr.RecordingStream, extra_paths: Mapping[str, np.ndarray]) -> None:
    """Reference paths (n, 3) on the ground, thin lines of their own colours (no labels: they would sit on the car)."""
    palette = [(0, 200, 255), (255, 0, 200), (120, 255, 0), (255, 80, 80), (180, 120, 255)]
    for k, (name, pts) in enumerate(extra_paths.items()):
        rec.log(f"world/extra_paths/{rr.escape_entity_path_part(name)}",
                rr.LineStrips3D([pts + [0.0, 0.0, 0.015]], colors=palette[k % len(palette)], radii=-1.0),
                static=True, strict=True)


def _mesh(mesh: Mesh, colour=None) -> rr.Mesh3D:
    return rr.Mesh3D(vertex_positions=mesh.positions, triangle_indices=mesh.triangles, vertex_normals=mesh.normals,
                     vertex_colors=None if colour is not None else mesh.colours,
                     albedo_factor=None if colour is None else (*colour, 255))


def body_mesh(car: CarGeometry) -> Mesh:
    """The car body of ``car``'s proportions (its box is the vehicle file's body: length,
    width and 0.7 of its height, :func:`vehsim.model.body_box`)."""
    half, centre = car.body_half_size, car.body_center
    wheel_z = float(np.mean(car.wheel_positions[:, 2]))
    ground = wheel_z - car.wheel_radius
    height = 2.0 * half[2] / 0.7
    front = float(car.wheel_positions[:2, 0].mean())
    rear = float(car.wheel_positions[2:, 0].mean())
    return car_body(2 * half[0], 2 * half[1], height, (front, rear), wheel_z, car.wheel_radius, ground, centre[0])


def log_car_shapes(rec: rr.RecordingStream, car: CarGeometry, root: str = "world/car",
                   colour: tuple[int, int, int] | None = None) -> None:
    """The body mesh and each wheel's tyre and spokes (static, in their own frames)."""
    rec.log(f"{root}/body", _mesh(body_mesh(car), colour), static=True, strict=True)
    spokes = wheel_spokes(car.wheel_radius, car.wheel_width)
    for w in WHEELS:
        rec.log(f"{root}/wheel_{w}/rim/tyre",
                rr.Cylinders3D(lengths=[car.wheel_width], radii=[car.wheel_radius],
                               rotation_axis_angles=[rr.RotationAxisAngle(axis=(1.0, 0.0, 0.0), radians=0.5 * np.pi)],
                               colors=(28, 28, 28), fill_mode=rr.components.FillMode.Solid), static=True, strict=True)
        rec.log(f"{root}/wheel_{w}/rim/spokes", rr.LineStrips3D(spokes, colors=WHEEL_COLOURS[w], radii=0.015),
                static=True, strict=True)


def log_car_motion(rec: rr.RecordingStream, time_col: rr.TimeColumn, ch: Mapping[str, np.ndarray],
                   car: CarGeometry, root: str = "world/car", forces: bool = True) -> None:
    """The car's pose, each wheel's travel + steer and spin, and the horizontal tyre force at
    each contact patch (in the steered wheel frame), coloured by friction utilisation."""
    n = ch["t"].shape[0]
    zeros = np.zeros(n)

    def get(name: str) -> np.ndarray:
        return ch.get(name, zeros)

    rec.send_columns(root, indexes=[time_col], columns=rr.Transform3D.columns(
        translation=np.column_stack((get("x"), get("y"), get("z"))),
        quaternion=quat_zyx(get("roll"), get("pitch"), get("yaw"))), strict=True)
    contact = np.tile([0.0, 0.0, -car.wheel_radius + 0.03], (n, 1))
    for i, w in enumerate(WHEELS):
        hub = np.tile(np.asarray(car.wheel_positions[i], dtype=float), (n, 1))
        hub[:, 2] += get(f"susp_travel_{w}")
        rec.send_columns(f"{root}/wheel_{w}", indexes=[time_col], columns=rr.Transform3D.columns(
            translation=hub, quaternion=quat_axis(get(f"steer_{w}"), 2)), strict=True)
        if f"omega_{w}" in ch:
            rec.send_columns(f"{root}/wheel_{w}/rim", indexes=[time_col], columns=rr.Transform3D.columns(
                quaternion=quat_axis(spin_angle(ch["t"], ch[f"omega_{w}"]), 1)), strict=True)
        if forces and f"fx_{w}" in ch and f"fy_{w}" in ch:
            fx, fy = ch[f"fx_{w}"], ch[f"fy_{w}"]
            vec = np.column_stack((fx, fy, zeros)) * FORCE_ARROW_SCALE
            colours = utilisation_colours(fx, fy, get(f"fz_{w}"), ch.get(f"mu_road_{w}", np.ones(n)))
            rec.log(f"{root}/wheel_{w}/force", rr.Arrows3D.from_fields(radii=0.03), static=True, strict=True)
            rec.send_columns(f"{root}/wheel_{w}/force", indexes=[time_col],
                             columns=rr.Arrows3D.columns(vectors=vec, origins=contact, colors=colours), strict=True)


def log_car_marker(rec: rr.RecordingStream, time_col: rr.TimeColumn, ch: Mapping[str, np.ndarray], ground: np.ndarray,
                   entity: str = "world/car_marker", colour=(255, 255, 255), label: str | None = None) -> None:
    """A dot of fixed screen size at the car, so the overview shows where it is at every zoom."""
    rec.log(entity, rr.Points3D.from_fields(radii=-4.0, colors=colour, labels=label, show_labels=label is not None),
            static=True, strict=True)
    rec.send_columns(entity, indexes=[time_col], columns=rr.Points3D.columns(
        positions=np.column_stack((ch["x"], ch["y"], ground + 1.6))), strict=True)


def log_camera(rec: rr.RecordingStream, name: str, time_col: rr.TimeColumn | None, track: CameraTrack) -> str:
    """A camera entity (Pinhole, invisible frustum) with its pose per sample (static when one)."""
    entity = f"{CAMERA_ROOT}/{name}"
    rec.log(entity, rr.Pinhole(fov_y=track.fov_y, aspect_ratio=16 / 9, camera_xyz=rr.ViewCoordinates.RDF,
                               image_plane_distance=0.01, line_width=0.0, color=(0, 0, 0, 0)), static=True, strict=True)
    quats = rotation_quaternions(track.rotations)
    if time_col is None or track.positions.shape[0] == 1:
        rec.log(entity, rr.Transform3D(translation=track.positions[0], quaternion=quats[0]), static=True, strict=True)
    else:
        rec.send_columns(entity, indexes=[time_col],
                         columns=rr.Transform3D.columns(translation=track.positions, quaternion=quats), strict=True)
    return entity
