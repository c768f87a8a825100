"""The recording of a study (``study.rrd``): several runs side by side, each under
``runs/<label>/`` (``plots/<channel>``, ``world/trajectory``, ``world/car``, ``phase_plane``),
with a blueprint that overlays them."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from vehsim.rerun_log.blueprint import top_eye, with_panels
from vehsim.rerun_log.geometry import quat_zyx
from vehsim.rerun_log.phase import PHASE_ENTITY, PhaseFrame, log_phase_axes, log_phase_run, phase_frame, phase_view
from vehsim.rerun_log.series import log_series
from vehsim.rerun_log.stream import entity_part, recording, time_column, validate_channels

# Run colours of a study (qualitative palette, distinct on the dark viewer background).
RUN_COLOURS = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207), (127, 127, 127),
)


def write_study_recording(
    path: str | Path,
    runs: Sequence[tuple[str, Mapping[str, np.ndarray]]],
    overlay: Sequence[tuple[str, str]],
    *,
    body_half_size: tuple[float, float, float] = (2.2, 0.9, 0.5),
    recording_name: str = "vehsim study",
    application_id: str = "vehsim",
) -> Path:
    """Write several runs into one .rrd, each under ``runs/<label>/``, overlaid by the blueprint.

    `runs`: (label, channels) with labels unique; channels as for :func:`write_rrd` (each run
    has its own `t` [s], all runs share the `time` timeline from their start). `overlay`:
    (channel, view title) plotted for every run in one view each. Per run: the overlay channels
    (``plots/<channel>``), its trajectory and a car box moving along it (``world/...``,
    `body_half_size` [m]), and its phase-plane trajectory when it has beta and beta_rate.
    """
    path = Path(path)
    labels = [label for label, _ in runs]
    if len(set(labels)) != len(labels):
        raise ValueError(f"study run labels must be unique, got {labels}")
    chans = [validate_channels(ch) for _, ch in runs]
    parts = {label: f"runs/{entity_part(label)}" for label in labels}
    colours = {label: RUN_COLOURS[i % len(RUN_COLOURS)] for i, label in enumerate(labels)}
    phased = [(label, ch) for label, ch in zip(labels, chans) if "beta" in ch and "beta_rate" in ch]
    frame = phase_frame([c["beta"] for _, c in phased], [c["beta_rate"] for _, c in phased]) if phased else None
    xs = [c["x"] for c in chans if "x" in c and "y" in c]
    ys = [c["y"] for c in chans if "x" in c and "y" in c]
    eye = top_eye(np.concatenate(xs), np.concatenate(ys)) if xs else None

    views: list[rrb.View] = []
    for channel, title in overlay:
        entities = [f"+ /{parts[label]}/plots/{entity_part(channel)}" for label, ch in zip(labels, chans) if channel in ch]
        if entities:
            views.append(rrb.TimeSeriesView(origin="/", contents=entities, name=title, plot_legend=rrb.Corner2D.LeftTop))
    scene = rrb.Spatial3DView(origin="/", contents=[f"+ /{p}/world/**" for p in parts.values()], name="Trajectories",
                              eye_controls=eye)
    left: list[rrb.View] = [scene]
    if frame is not None:
        left.append(phase_view(frame, "/", [f"+ /{PHASE_ENTITY}/**"] + [f"+ /{parts[label]}/{PHASE_ENTITY}/**"
                                                                       for label, _ in phased]))
    root = rrb.Horizontal(rrb.Vertical(*left), rrb.Grid(*views, name="Overlays"), column_shares=[2, 3], name="Overview") if views \
        else rrb.Vertical(*left)
    if frame is not None and len(phased) > 1:
        # the phase planes side by side too, one per run on the same axes (the overlay hides
        # a small trajectory under a large one)
        side = [phase_view(frame, "/", [f"+ /{PHASE_ENTITY}/**", f"+ /{parts[label]}/{PHASE_ENTITY}/**"], name=label)
                for label, _ in phased]
        root = rrb.Tabs(root,
                        rrb.Grid(*side, name="Phase planes side by side"))
    path.parent.mkdir(parents=True, exist_ok=True)
    with recording(path, with_panels(root), application_id, recording_name) as rec:
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, strict=True)
        if frame is not None:
            log_phase_axes(rec, PHASE_ENTITY, frame)
        for label, ch in zip(labels, chans):
            _log_study_run(rec, parts[label], label, ch, overlay, colours[label], body_half_size, frame)
    return path


def _log_study_run(rec: rr.RecordingStream, root: str, label: str, ch: Mapping[str, np.ndarray],
                   overlay: Sequence[tuple[str, str]], colour: tuple[int, int, int],
                   body_half_size: tuple[float, float, float], frame: PhaseFrame | None) -> None:
    """One run of a study under `root`: overlay series, trajectory + car, phase plane."""
    time_col = time_column(ch["t"])
    for channel, _ in overlay:
        if channel in ch:
            log_series(rec, f"{root}/plots/{entity_part(channel)}", time_col, ch[channel], label, colour)
    if "x" in ch and "y" in ch:
        z = ch.get("z", np.zeros_like(ch["x"]))
        rec.log(f"{root}/world/trajectory",
                rr.LineStrips3D([np.column_stack((ch["x"], ch["y"], z))], colors=colour, radii=0.05, labels=label),
                static=True, strict=True)
        zeros = np.zeros_like(ch["x"])
        rec.send_columns(
            f"{root}/world/car",
            indexes=[time_col],
            columns=rr.Transform3D.columns(
                translation=np.column_stack((ch["x"], ch["y"], z)),
                quaternion=quat_zyx(*(ch.get(k, zeros) for k in ("roll", "pitch", "yaw"))),
            ),
            strict=True,
        )
        rec.log(f"{root}/world/car/body",
                rr.Boxes3D(half_sizes=[body_half_size], colors=colour, fill_mode=rr.components.FillMode.Solid),
                static=True, strict=True)
    if frame is not None and "beta" in ch and "beta_rate" in ch:
        log_phase_run(rec, f"{root}/{PHASE_ENTITY}", time_col, frame, ch["beta"], ch["beta_rate"],
                      line=colour, points=colour, label=label)
