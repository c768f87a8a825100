"""The recording of one run (``run.rrd``): the static scene (road patches, trajectory, extra
paths, cones), the moving car, every channel as a time series, the phase plane, and the
default blueprint (see :mod:`vehsim.rerun_log` for the entity tree)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import rerun as rr

from vehsim.channels import estimate_truth_pairs
from vehsim.rerun_log.blueprint import run_blueprint, top_eye
from vehsim.rerun_log.geometry import (
    MU_HIGH,
    MU_LOW,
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
from vehsim.rerun_log.phase import PHASE_ENTITY, log_phase_axes, log_phase_band, log_phase_run, phase_frame
from vehsim.rerun_log.series import log_series, scalar_specs
from vehsim.rerun_log.stream import entity_part, recording, time_column, validate_channels

# Tyre force arrows: 1 m of arrow per 5 kN keeps a ~4 kN wheel load inside the wheel arch.
FORCE_ARROW_SCALE = 1.0 / 5000.0  # m/N

# Patches are stacked 1 mm apart (first patch lowest) so overlapping patches do not z-fight;
# visually they are all on the road plane z = 0.
PATCH_Z_STEP = 1e-3  # m


def write_rrd(
    path: str | Path,
    channels: Mapping[str, np.ndarray],
    car: CarGeometry,
    road_patches: Sequence[tuple[np.ndarray, float]] = (),
    *,
    recording_name: str = "vehsim run",
    application_id: str = "vehsim",
    extra_paths: Mapping[str, np.ndarray] = {},  # noqa: B006 - read-only default, never mutated
    cones: np.ndarray | None = None,
    cone_radius: float = 0.1,
    cones_hit: Sequence[int] = (),
    phase_band: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    units: Mapping[str, str] | None = None,
) -> Path:
    """Write a run to a Rerun .rrd file with a default blueprint; returns the path.

    `units`: the units of the off-contract (ECU-side) channels, for the plot legends. Each
    truth channel that estimators estimate gets one view in the Estimates tab, the truth with
    every estimate of it (one colour per estimator).

    `channels` maps name -> 1D array, all the same length, and must contain `t` [s].
    Channels not present are skipped (the car is drawn with zero for missing pose /
    steer / spin / travel channels; the phase plane needs `beta` and `beta_rate`).
    `phase_band`: seed 000 eq 32 parameters (A [1/s], B1, B2 [rad/s]) per sample, drawn as
    the boundary lines A beta + beta_dot = B1, B2 (static when constant).  Uses its own
    RecordingStream, so concurrent or repeated calls in one process do not interfere.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ch = validate_channels(channels)
    t = ch["t"]
    n = t.shape[0]
    wheel_pos = np.asarray(car.wheel_positions, dtype=np.float64)
    if wheel_pos.shape != (4, 3):
        raise ValueError(f"car.wheel_positions must have shape (4, 3) (fl, fr, rl, rr), got {wheel_pos.shape}")

    # Validate everything before the file is opened, so bad input leaves no half-written file.
    patches = _validate_patches(road_patches)
    paths = _validate_paths(extra_paths)
    cone_pts = None
    if cones is not None:
        cone_pts = _validate_paths({"cones": cones})["cones"]

    band = None if phase_band is None else tuple(np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)) for v in phase_band)

    # Build the data-independent parts first; the blueprint needs to know which plots exist.
    pairs = estimate_truth_pairs(ch)
    specs = scalar_specs(ch, {est for est, _ in pairs}, units or {})
    entity_of = {channel: entity for channel, entity, _, _ in specs}
    by_truth: dict[str, list[str]] = {}
    for est, truth in pairs:
        by_truth.setdefault(truth, []).append(est)
    frame = phase_frame([ch["beta"]], [ch["beta_rate"]]) if "beta" in ch and "beta_rate" in ch else None
    blueprint = run_blueprint(
        list(entity_of.values()),
        has_legend=bool(patches),
        phase=frame,
        estimates=[(f"{truth}: estimates vs truth", [entity_of[e] for e in ests] + [entity_of[truth]])
                   for truth, ests in by_truth.items()],
        overview_eye=top_eye(ch.get("x"), ch.get("y")),
    )
    with recording(path, blueprint, application_id, recording_name) as rec:
        time_col = time_column(t)

        _log_static_scene(rec, ch, car, patches, paths)
        if cone_pts is not None and len(cone_pts):
            _log_cones(rec, cone_pts, cone_radius, cones_hit)
        _log_car(rec, time_col, ch, car, wheel_pos, n)
        for channel, entity, label, colour in specs:
            log_series(rec, entity, time_col, ch[channel], label, colour)
        if frame is not None:
            log_phase_axes(rec, PHASE_ENTITY, frame)
            log_phase_run(rec, PHASE_ENTITY, time_col, frame, ch["beta"], ch["beta_rate"],
                          line=(150, 150, 150), points=(200, 30, 30))
            if band is not None:
                log_phase_band(rec, f"{PHASE_ENTITY}/band", time_col, frame, band)
    return path


def _log_cones(rec: rr.RecordingStream, cones: np.ndarray, radius: float, hit: Sequence[int]) -> None:
    """Cones as orange points of the cone base radius; the ones touched in the run in red."""
    colours = np.tile(np.array([255, 140, 0], dtype=np.uint8), (cones.shape[0], 1))
    hit_idx = np.asarray(list(hit), dtype=int)
    if hit_idx.size:
        colours[hit_idx] = (220, 0, 0)
    pts = cones.copy()
    pts[:, 2] += radius  # sit on the road
    rec.log("world/cones", rr.Points3D(pts, radii=radius, colors=colours), static=True, strict=True)


def _validate_patches(road_patches: Sequence[tuple[np.ndarray, float]]) -> list[tuple[np.ndarray, float]]:
    out = []
    for i, (poly, mu) in enumerate(road_patches):
        poly = np.asarray(poly, dtype=np.float64)
        if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
            raise ValueError(f"road patch {i}: polygon must have shape (N>=3, 2) world xy [m], got {poly.shape}")
        if np.allclose(poly[0], poly[-1]):
            poly = poly[:-1]  # closed ring given: drop the repeated vertex
        if poly.shape[0] < 3 or not np.isfinite(poly).all() or not np.isfinite(mu):
            raise ValueError(f"road patch {i}: polygon needs >= 3 distinct finite vertices and a finite mu, got mu={mu!r}")
        out.append((poly, float(mu)))
    return out


def _validate_paths(extra_paths: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {}
    for name, pts in extra_paths.items():
        pts = np.asarray(pts, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] not in (2, 3):
            raise ValueError(f"extra path {name!r} must have shape (N, 2) or (N, 3) [m], got {pts.shape}")
        if pts.shape[1] == 2:
            pts = np.column_stack((pts, np.zeros(pts.shape[0])))  # planar path drawn on the road plane
        out[name] = pts
    return out


def _log_static_scene(
    rec: rr.RecordingStream,
    ch: Mapping[str, np.ndarray],
    car: CarGeometry,
    road_patches: Sequence[tuple[np.ndarray, float]],  # validated: (polygon (N, 2), mu)
    extra_paths: Mapping[str, np.ndarray],  # validated: (N, 3)
) -> None:
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, strict=True)
    _log_road(rec, road_patches)
    _log_paths(rec, ch, extra_paths)
    _log_car_shapes(rec, car)


def _log_road(rec: rr.RecordingStream, road_patches: Sequence[tuple[np.ndarray, float]]) -> None:
    """Each friction patch as a flat mesh coloured by mu with a labelled outline, and the legend."""
    legend = [
        "## Road friction patches",
        "",
        f"Colour: light blue = mu <= {MU_LOW:g} -> dark grey = mu >= {MU_HIGH:g} (linear).",
        "",
        "| patch | mu | colour (RGB) |",
        "|---|---|---|",
    ]
    for i, (poly, mu) in enumerate(road_patches):
        colour = mu_colour(mu)
        z = PATCH_Z_STEP * i
        verts = np.column_stack((poly, np.full(poly.shape[0], z)))
        rec.log(
            f"world/road/patch_{i}",
            rr.Mesh3D(
                vertex_positions=verts,
                triangle_indices=triangulate(poly),
                vertex_normals=np.tile([0.0, 0.0, 1.0], (poly.shape[0], 1)),
                albedo_factor=(*colour, 255),
            ),
            static=True,
            strict=True,
        )
        rec.log(
            f"world/road/patch_{i}/outline",
            rr.LineStrips3D(
                [np.vstack((verts, verts[:1])) + [0.0, 0.0, 0.5 * PATCH_Z_STEP]],
                colors=(30, 30, 30),
                radii=0.03,
                labels=f"mu={mu:.2f}",
                show_labels=True,
            ),
            static=True,
            strict=True,
        )
        legend.append(f"| patch_{i} | {mu:.3f} | {colour} |")
    if road_patches:
        rec.log("road/legend", rr.TextDocument("\n".join(legend), media_type="text/markdown"), static=True, strict=True)


def _log_paths(rec: rr.RecordingStream, ch: Mapping[str, np.ndarray], extra_paths: Mapping[str, np.ndarray]) -> None:
    """The run's trajectory and the extra (reference) paths as static lines."""
    if "x" in ch and "y" in ch:
        z = ch.get("z", np.zeros_like(ch["x"]))
        rec.log(
            "world/trajectory",
            rr.LineStrips3D([np.column_stack((ch["x"], ch["y"], z))], colors=(255, 200, 0), radii=0.05),
            static=True,
            strict=True,
        )

    palette = [(0, 200, 255), (255, 0, 200), (120, 255, 0), (255, 80, 80), (180, 120, 255)]
    for k, (name, pts) in enumerate(extra_paths.items()):
        rec.log(
            f"world/extra_paths/{entity_part(name)}",
            rr.LineStrips3D([pts], colors=palette[k % len(palette)], radii=0.04, labels=name),
            static=True,
            strict=True,
        )


def _log_car_shapes(rec: rr.RecordingStream, car: CarGeometry) -> None:
    """The body box and each wheel's tyre cylinder and spokes."""
    # Car geometry is static in its own frames; only the transforms move.
    rec.log(
        "world/car/body",
        rr.Boxes3D(
            half_sizes=[car.body_half_size],
            centers=[car.body_center],
            colors=(170, 30, 30),
            fill_mode=rr.components.FillMode.Solid,
        ),
        static=True,
        strict=True,
    )
    spokes = wheel_spokes(car.wheel_radius, car.wheel_width)
    for w in WHEELS:
        rec.log(
            f"world/car/wheel_{w}/rim/tyre",
            rr.Cylinders3D(
                lengths=[car.wheel_width],
                radii=[car.wheel_radius],
                # Cylinders run along +z by default; turn the axis onto the axle (y).
                rotation_axis_angles=[rr.RotationAxisAngle(axis=(1.0, 0.0, 0.0), radians=0.5 * np.pi)],
                colors=(35, 35, 35),
                fill_mode=rr.components.FillMode.Solid,
            ),
            static=True,
            strict=True,
        )
        rec.log(
            f"world/car/wheel_{w}/rim/spokes",
            rr.LineStrips3D(spokes, colors=WHEEL_COLOURS[w], radii=0.012),
            static=True,
            strict=True,
        )


def _log_car(
    rec: rr.RecordingStream,
    time_col: rr.TimeColumn,
    ch: Mapping[str, np.ndarray],
    car: CarGeometry,
    wheel_pos: np.ndarray,
    n: int,
) -> None:
    zeros = np.zeros(n)
    t = ch["t"]

    def get(name: str) -> np.ndarray:
        return ch.get(name, zeros)

    rec.send_columns(
        "world/car",
        indexes=[time_col],
        columns=rr.Transform3D.columns(
            translation=np.column_stack((get("x"), get("y"), get("z"))),
            quaternion=quat_zyx(get("roll"), get("pitch"), get("yaw")),
        ),
        strict=True,
    )
    contact = np.tile([0.0, 0.0, -car.wheel_radius], (n, 1))  # contact patch in the (non-spinning) hub frame
    for i, w in enumerate(WHEELS):
        # Hub frame: design centre moved up by suspension compression, steered about chassis z.
        hub = np.tile(wheel_pos[i], (n, 1))
        hub[:, 2] += get(f"susp_travel_{w}")
        rec.send_columns(
            f"world/car/wheel_{w}",
            indexes=[time_col],
            columns=rr.Transform3D.columns(translation=hub, quaternion=quat_axis(get(f"steer_{w}"), 2)),
            strict=True,
        )
        # Rim frame: spin about the axle; a separate entity so the force arrow does not spin.
        if f"omega_{w}" in ch:
            rec.send_columns(
                f"world/car/wheel_{w}/rim",
                indexes=[time_col],
                columns=rr.Transform3D.columns(quaternion=quat_axis(spin_angle(t, ch[f"omega_{w}"]), 1)),
                strict=True,
            )
        force_names = [f"{c}_{w}" for c in ("fx", "fy", "fz")]
        if any(name in ch for name in force_names):
            # Forces are taken in the steered tyre frame (x along the wheel heading), like the hub frame.
            vec = np.column_stack([get(name) for name in force_names]) * FORCE_ARROW_SCALE
            rec.send_columns(
                f"world/car/wheel_{w}/force",
                indexes=[time_col],
                columns=rr.Arrows3D.columns(vectors=vec, origins=contact),
                strict=True,
            )
            rec.log(
                f"world/car/wheel_{w}/force",
                rr.Arrows3D.from_fields(colors=WHEEL_COLOURS[w], radii=0.015),
                static=True,
                strict=True,
            )
