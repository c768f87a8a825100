"""The phase plane (beta, beta_rate) as a 2D view: its frame, axes with tick labels, a run's
trajectory and moving state, and seed 000 eq 32's stability band.

x = beta [rad], y = -PhaseFrame.scale * beta_rate (Rerun's 2D y axis points down and both axes
share one scale; the tick labels carry the true values).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from vehsim.rerun_log.stream import TIMELINE

PHASE_ENTITY = "phase_plane"
PHASE_VIEW_NAME = "Phase plane beta / beta_rate [deg, deg/s]"
_AXES_COLOUR = (110, 110, 110)
_BAND_COLOUR = (214, 39, 40)


@dataclass(frozen=True)
class PhaseFrame:
    """How (beta [rad], beta_rate [rad/s]) is drawn in a 2D view: x = beta, y = -scale beta_rate.

    Rerun's 2D y axis points down, hence the sign; both axes share one scale, hence `scale`
    (a power of ten, view units per rad/s) that gives beta_rate about the extent of beta.
    `half_x`, `half_y`: half extents of the drawn axes [view units].
    """

    scale: float
    half_x: float
    half_y: float

    def to_view(self, beta: np.ndarray, beta_rate: np.ndarray) -> np.ndarray:
        return np.column_stack((beta, -self.scale * np.asarray(beta_rate, dtype=np.float64)))


def phase_frame(betas: Sequence[np.ndarray], rates: Sequence[np.ndarray]) -> PhaseFrame:
    """The frame that holds every run's (beta, beta_rate), with 25 % margin (at least 5 mrad and
    5 mrad/s, so a straight run still gets readable axes)."""

    def reach(arrays: Sequence[np.ndarray]) -> float:
        peaks = [float(np.nanmax(np.abs(a))) for a in arrays if np.size(a) and np.isfinite(a).any()]
        return 1.25 * max(peaks + [0.004])

    bx, by = reach(betas), reach(rates)
    scale = 10.0 ** round(math.log10(bx / by))
    return PhaseFrame(scale, bx, by * scale)


def _nice_step(half: float) -> float:
    """A 1-2-5 tick step giving about three ticks on a half axis of length `half`."""
    raw = half / 3.0
    mag = 10.0 ** math.floor(math.log10(raw))
    return next(m * mag for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= raw)


def _ticks(half: float) -> np.ndarray:
    step = _nice_step(half)
    k = np.arange(1, int(half / step) + 1)
    return np.concatenate((-k[::-1], k)) * step


def log_phase_axes(rec: rr.RecordingStream, entity: str, frame: PhaseFrame,
                   units: tuple[str, str] = ("rad", "rad/s")) -> None:
    """Axes through the origin with ticks; labels give the beta and beta_rate values in ``units``."""
    hx, hy = frame.half_x, frame.half_y
    tick = 0.015 * max(hx, hy)
    xt, rt = _ticks(hx), _ticks(hy / frame.scale)  # tick values in rad and rad/s
    yt = -frame.scale * rt  # their view positions
    strips = [np.array([[-hx, 0.0], [hx, 0.0]]), np.array([[0.0, -hy], [0.0, hy]])]
    strips += [np.array([[v, -tick], [v, tick]]) for v in xt] + [np.array([[-tick, v], [tick, v]]) for v in yt]
    rec.log(f"{entity}/axes", rr.LineStrips2D(strips, colors=_AXES_COLOUR, radii=0.002 * max(hx, hy), draw_order=1.0),
            static=True, strict=True)
    # the axis names inside the frame (at 70 % of each half axis), so a small view does not cut them
    pos = np.vstack([np.column_stack((xt, np.full(xt.size, 3 * tick))), np.column_stack((np.full(yt.size, 3 * tick), yt)),
                     [[0.7 * hx, -4 * tick], [-0.45 * hx, -0.9 * hy]]])
    labels = [f"{v:g}" for v in xt] + [f"{v:g}" for v in rt] + [f"beta [{units[0]}]", f"beta_rate [{units[1]}]"]
    rec.log(f"{entity}/axes/ticks", rr.Points2D(pos, radii=1e-6 * max(hx, hy), labels=labels, colors=_AXES_COLOUR,
                                                show_labels=True), static=True, strict=True)


def log_phase_run(rec: rr.RecordingStream, entity: str, time_col: rr.TimeColumn, frame: PhaseFrame,
                  beta: np.ndarray, beta_rate: np.ndarray, *, line: tuple[int, int, int],
                  points: tuple[int, int, int], label: str | None = None) -> None:
    """The whole trajectory as a static line, and the state at each time as points (the view
    shows them from the start up to the time cursor, so the trajectory grows with it)."""
    xy = frame.to_view(beta, beta_rate)
    r = 0.004 * max(frame.half_x, frame.half_y)
    rec.log(f"{entity}/trajectory", rr.LineStrips2D([xy], colors=line, radii=0.4 * r, labels=label, draw_order=2.0),
            static=True, strict=True)
    rec.log(f"{entity}/state", rr.Points2D.from_fields(colors=points, radii=r, draw_order=3.0), static=True, strict=True)
    rec.send_columns(f"{entity}/state", indexes=[time_col], columns=rr.Points2D.columns(positions=xy), strict=True)


def log_phase_band(rec: rr.RecordingStream, entity: str, time_col: rr.TimeColumn, frame: PhaseFrame,
                   band: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    """Seed 000 eq 32 boundaries A beta + beta_dot = B1 and = B2 across the beta axis; one
    static pair when A, B1, B2 are constant, else a pair per time (a table lookup)."""
    a, b1, b2 = band
    beta = np.array([-frame.half_x, frame.half_x])

    def pair(k: int) -> list[np.ndarray]:
        return [frame.to_view(beta, b - a[k] * beta) for b in (b1[k], b2[k])]

    style = {"colors": _BAND_COLOUR, "radii": 0.003 * max(frame.half_x, frame.half_y), "draw_order": 2.5}
    if all(np.ptp(v) == 0.0 for v in band):
        rec.log(entity, rr.LineStrips2D(pair(0), labels=["eq 32: B1", "eq 32: B2"], **style), static=True, strict=True)
        return
    rec.log(entity, rr.LineStrips2D.from_fields(**style), static=True, strict=True)
    strips = [s for k in range(a.size) for s in pair(k)]
    rec.send_columns(entity, indexes=[time_col], columns=rr.LineStrips2D.columns(strips=strips).partition([2] * a.size),
                     strict=True)


def phase_view(frame: PhaseFrame, origin: str = PHASE_ENTITY, contents: Sequence[str] | str = "$origin/**",
               name: str = PHASE_VIEW_NAME) -> rrb.Spatial2DView:
    return rrb.Spatial2DView(
        origin=origin,
        contents=contents,
        name=name,
        visual_bounds=rrb.VisualBounds2D(x_range=(-frame.half_x, frame.half_x), y_range=(-frame.half_y, frame.half_y)),
        # Temporal points from the start to the cursor: the trajectory so far.
        time_ranges=rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                         end=rrb.TimeRangeBoundary.cursor_relative()),
    )

