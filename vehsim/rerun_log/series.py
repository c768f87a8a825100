"""The channels as plots: which channels share a plot (one entity each, one plotted unit each),
the plotted unit and scale (engineering units, :func:`vehsim.channels.display_unit`), the
legend and colours, and one column send per plot.

A plot group is one Rerun entity holding k series (a ``Scalars`` batch of k per row), so a run
with ~150 channels writes ~50 entities, not 150: the column sends are most of the recording's
cost. The Parquet keeps the SI values; the plotted values are ``factor x SI``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from vehsim.channels import display_unit, split_wheel
from vehsim.rerun_log.geometry import WHEEL_COLOURS, WHEELS
from vehsim.rerun_log.stream import entity_part

ECU_PREFIXES = ("sensor", "driver", "est", "ctrl", "cmd", "ecu")
MEASURED_COLOUR = (31, 119, 180)
REFERENCE_COLOUR = (255, 127, 0)
# estimators overlaid on one truth channel, in order of their ids (orange first; none of them
# a wheel colour, since per-wheel truths keep theirs)
ESTIMATE_COLOURS = ((255, 127, 0), (148, 103, 189), (140, 86, 75), (227, 119, 194), (188, 189, 34),
                    (23, 190, 207), (127, 127, 127))
_PALETTE = (MEASURED_COLOUR, REFERENCE_COLOUR, (44, 160, 44), (214, 39, 40), (148, 103, 189),
            (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207), (127, 127, 127))


@dataclass(frozen=True)
class Series:
    channel: str          # source channel (SI)
    label: str            # legend entry
    colour: tuple[int, int, int]


@dataclass(frozen=True)
class PlotGroup:
    """One plot's series: one entity, one plotted unit; plotted value = ``factor`` x SI value."""
    entity: str
    title: str
    unit: str
    factor: float
    series: tuple[Series, ...]

    @property
    def view_name(self) -> str:
        return f"{self.title} [{self.unit}]" if self.unit not in ("", "-") else self.title


# (entity under plots/, title, channels); each group's channels share one plotted unit.
_BODY_GROUPS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("yaw_rate", "Yaw rate", ("yaw_rate", "yaw_rate_ref")),
    ("ay", "Lateral acceleration", ("ay",)),
    ("ax", "Longitudinal acceleration", ("ax",)),
    ("beta", "Sideslip angle", ("beta",)),
    ("beta_rate", "Sideslip rate", ("beta_rate",)),
    ("speed", "Speed", ("speed",)),
    ("vx", "Longitudinal velocity", ("vx",)),
    ("vy_vz", "Lateral and vertical velocity", ("vy", "vz")),
    ("roll_pitch", "Roll and pitch angle", ("roll", "pitch")),
    ("yaw", "Yaw angle", ("yaw",)),
    ("heading_rate", "Heading rate d(yaw)/dt and body yaw rate", ("heading_rate", "yaw_rate")),
    ("a_ground", "Ground-plane acceleration (heading frame)", ("ax_ground", "ay_ground")),
    ("body_rates", "Roll and pitch rate", ("roll_rate", "pitch_rate")),
    ("x", "Position x", ("x",)),
    ("y", "Position y", ("y",)),
    ("z", "CG height z", ("z",)),
    ("imu_f", "IMU specific force (ideal)", ("imu_fx", "imu_fy", "imu_fz")),
    ("imu_w", "IMU angular rate (ideal)", ("imu_wx", "imu_wy", "imu_wz")),
    ("axle_fy", "Axle lateral force", ("fy_front", "fy_rear")),
)
# per-wheel quantity -> (entity under plots/, title)
_WHEEL_GROUPS: tuple[tuple[str, str, str], ...] = (
    ("omega", "wheel_speed", "Wheel spin rate"),
    ("kappa", "slip_ratio", "Slip ratio"),
    ("alpha", "slip_angle", "Slip angle"),
    ("gamma", "camber", "Inclination angle"),
    ("fx", "tyre_fx", "Tyre Fx"),
    ("fy", "tyre_fy", "Tyre Fy"),
    ("fz", "tyre_fz", "Tyre Fz"),
    ("mx", "tyre_mx", "Tyre Mx"),
    ("my", "tyre_my", "Tyre My"),
    ("mz", "tyre_mz", "Tyre Mz"),
    ("re", "rolling_radius", "Effective rolling radius"),
    ("mu_road", "mu_road", "Road mu"),
    ("steer", "steer", "Road-wheel steer angle"),
    ("susp_travel", "susp_travel", "Suspension travel"),
    ("torque_motor", "torque_motor", "Motor torque"),
    ("torque_cmd", "torque_cmd", "Commanded motor torque"),
    ("torque_brake", "torque_brake", "Brake torque"),
    ("brake_pressure", "brake_pressure", "Brake pressure"),
)
_TORQUE_KINDS = (("torque_cmd", "commanded", (120, 120, 120)), ("torque_motor", "motor", MEASURED_COLOUR),
                 ("torque_brake", "brake", (214, 39, 40)))

def wheel_ground_speeds(ch: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Display-only channels ``review.omega_re_<w>`` = omega_w x re_w [m/s]: each wheel's
    circumferential speed, comparable with the car's (none without omega and re)."""
    if not all(f"omega_{w}" in ch and f"re_{w}" in ch for w in WHEELS):
        return {}
    return {f"review.omega_re_{w}": ch[f"omega_{w}"] * ch[f"re_{w}"] for w in WHEELS}


def _group(entity: str, title: str, channels: Sequence[str], ch: Mapping[str, np.ndarray],
           units: Mapping[str, str], colours: Sequence[tuple[int, int, int]] | None = None,
           labels: Sequence[str] | None = None) -> list[PlotGroup]:
    """The group of the ``channels`` present, split by plotted unit (one group per unit)."""
    by_unit: dict[tuple[str, float], list[int]] = {}
    for k, c in enumerate(channels):
        if c in ch:
            by_unit.setdefault(display_unit(c, units.get(c)), []).append(k)
    out = []
    for (unit, factor), idx in by_unit.items():
        series = tuple(Series(channels[k], (labels or channels)[k],
                              (colours or _PALETTE)[k % len(colours or _PALETTE)]) for k in idx)
        suffix = "" if len(by_unit) == 1 else f"/{entity_part(unit)}"
        out.append(PlotGroup(entity + suffix, title, unit, factor, series))
    return out


def plot_groups(ch: Mapping[str, np.ndarray], units: Mapping[str, str] = {}) -> list[PlotGroup]:  # noqa: B006
    """Every plot of a run: the truth groups, per-wheel groups, per-wheel torques, the wheel
    ground speeds, and the ECU-side channels grouped by prefix, plug-in id and plotted unit;
    any other channel gets a plot of its own under ``plots/other`` (nothing is dropped)."""
    groups: list[PlotGroup] = []
    used = {"t"}
    for entity, title, channels in _BODY_GROUPS:
        colours = (MEASURED_COLOUR, REFERENCE_COLOUR) if entity == "yaw_rate" else None
        labels = ("measured", "reference (seed 000 eqs 29-31)") if entity == "yaw_rate" else None
        groups += _group(f"plots/{entity}", title, channels, ch, units, colours, labels)
        used.update(channels)
    wheel_colours = [WHEEL_COLOURS[w] for w in WHEELS]
    for qty, entity, title in _WHEEL_GROUPS:
        channels = [f"{qty}_{w}" for w in WHEELS]
        groups += _group(f"plots/{entity}", title, channels, ch, units, wheel_colours, list(WHEELS))
        used.update(channels)
    for w in WHEELS:
        channels = [f"{qty}_{w}" for qty, _, _ in _TORQUE_KINDS]
        groups += _group(f"plots/torque/{w}", f"Torques {w}", channels, ch, units,
                         [c for _, _, c in _TORQUE_KINDS], [k for _, k, _ in _TORQUE_KINDS])
    steering = [c for c in ("driver.steering_wheel_angle", "sensor.steering_wheel_angle") if c in ch]
    groups += _group("plots/steering_wheel", "Steering-wheel angle", steering, ch, units, labels=
                     [c.split(".")[0] for c in steering])
    used.update(steering)
    if all(f"omega_{w}" in ch and f"re_{w}" in ch for w in WHEELS) and "speed" in ch:
        channels = ["speed"] + [f"review.omega_re_{w}" for w in WHEELS]     # wheel_ground_speeds
        groups.append(PlotGroup("plots/wheel_ground_speed", "Wheel speed x Re and car speed", "km/h", 3.6,
                                tuple(Series(c, label, colour) for c, label, colour in
                                      zip(channels, ["car", *WHEELS], [(230, 230, 230), *wheel_colours]))))
    groups += _ecu_groups([c for c in sorted(ch) if c not in used], ch, units)
    return groups


def _ecu_groups(rest: Sequence[str], ch: Mapping[str, np.ndarray], units: Mapping[str, str]) -> list[PlotGroup]:
    """ECU-side channels by (prefix[.id], plotted unit): ``sensor/deg_s``, ``ctrl/abs/pct``...
    Compute times (``ecu.<id>.compute_us``) share one plot; off-contract channels one each."""
    buckets: dict[tuple[str, str, float], list[str]] = {}
    other = []
    for c in rest:
        if c.startswith(("est.", "ctrl.")) and c.count(".") >= 2:
            owner = ".".join(c.split(".")[:2])
        elif c.startswith("ecu.") and c.endswith(".compute_us"):
            owner = "ecu"
        elif c.split(".", 1)[0] in ECU_PREFIXES and "." in c:
            owner = c.split(".", 1)[0]
        else:
            other.append(c)
            continue
        unit, factor = display_unit(c, units.get(c))
        buckets.setdefault((owner, unit, factor), []).append(c)
    groups = []
    for (owner, unit, factor), channels in buckets.items():
        entity = "/".join(entity_part(p) for p in owner.split(".")) + f"/{entity_part(_unit_slug(unit))}"
        labels = [c[len(owner) + 1:] if owner != "ecu" else c.split(".")[1] for c in channels]
        title = "compute time per update" if owner == "ecu" else owner
        groups.append(PlotGroup(entity, title, unit, factor,
                                tuple(Series(c, lab, _PALETTE[k % len(_PALETTE)])
                                      for k, (c, lab) in enumerate(zip(channels, labels)))))
    for c in other:
        groups += _group(f"plots/other/{entity_part(c)}", c, [c], ch, units)
    return groups


def _unit_slug(unit: str) -> str:
    return {"": "no_unit", "-": "no_unit", "%": "percent"}.get(unit, unit.replace("/", "_per_").replace(" ", "_")
                                                                  .replace("^", ""))


def _sigma_names(estimate: str) -> list[str]:
    """Where an estimator puts the standard deviation of ``estimate``: ``<name>_sigma``, or
    for a per-wheel ``<name>_<w>``, ``<name>_sigma_<w>``."""
    base, w = split_wheel(estimate)
    return [f"{estimate}_sigma"] + ([f"{base}_sigma_{w}"] if w else [])


def estimate_groups(ch: Mapping[str, np.ndarray], pairs: Sequence[tuple[str, str]],
                    units: Mapping[str, str] = {}) -> tuple[list[PlotGroup], dict[str, np.ndarray]]:  # noqa: B006
    """Estimate-vs-truth plots (``estimates/<truth>``: the truth, every estimate of it, and each
    estimate +-1 sigma where its estimator gives ``<name>_sigma``) and each estimator's model
    probabilities (``estimates/probabilities/<id>``: its ``prob_*``); with the display-only
    channels (the sigma bounds) they read."""
    extra: dict[str, np.ndarray] = {}
    by_truth: dict[str, list[str]] = {}
    for est, truth in pairs:
        by_truth.setdefault(truth, []).append(est)
    colour_of = estimate_colours([e for e, _ in pairs])
    groups = []
    for truth, ests in by_truth.items():
        unit, factor = display_unit(truth, units.get(truth))
        series = [Series(truth, "truth", (235, 235, 235))]
        for e in ests:
            pid = e.split(".")[1]
            series.append(Series(e, pid, colour_of[e]))
            sigma = next((c for c in _sigma_names(e) if c in ch), None)
            if sigma is not None:
                faint = tuple(int(0.55 * c) for c in colour_of[e])
                for sign, tag in ((1.0, "+"), (-1.0, "-")):
                    extra[f"{e}{tag}sigma"] = np.asarray(ch[e]) + sign * np.asarray(ch[sigma])
                    series.append(Series(f"{e}{tag}sigma", f"{pid} {tag}1 sigma", faint))
        groups.append(PlotGroup(f"estimates/{entity_part(truth)}", f"{truth}: estimates vs truth", unit, factor,
                                tuple(series)))
    probs: dict[str, list[str]] = {}
    for c in sorted(ch):
        if c.startswith("est.") and c.count(".") >= 2 and c.rsplit(".", 1)[-1].startswith("prob_"):
            probs.setdefault(c.split(".")[1], []).append(c)
    for pid, channels in probs.items():
        groups += _group(f"estimates/probabilities/{entity_part(pid)}", f"{pid}: model probabilities", channels, ch,
                         units, labels=[c.rsplit(".", 1)[-1].removeprefix("prob_") for c in channels])
    return groups, extra


def braking_channels(ch: Mapping[str, np.ndarray], t_brake: float) -> dict[str, np.ndarray]:
    """Display-only channels of the braking page from ``t_brake`` [s] on (0 before): the path
    length travelled [m] and the lateral deviation [m], the displacement across the heading
    the car had at ``t_brake`` (+ to its left)."""
    t = ch["t"]
    k0 = min(int(np.searchsorted(t, t_brake)), t.size - 1)
    on = t >= t[k0]
    ds = np.concatenate(([0.0], np.hypot(np.diff(ch["x"]), np.diff(ch["y"]))))
    dist = np.where(on, np.cumsum(np.where(on, ds, 0.0)), 0.0)
    psi0 = float(ch["yaw"][k0]) if "yaw" in ch else 0.0
    lat = -(ch["x"] - ch["x"][k0]) * np.sin(psi0) + (ch["y"] - ch["y"][k0]) * np.cos(psi0)
    return {"review.braking_distance": dist, "review.lateral_deviation": np.where(on, lat, 0.0)}


def group_values(group: PlotGroup, ch: Mapping[str, np.ndarray]) -> np.ndarray:
    """(n, k) plotted values of a group's k series (``ch`` with the display-only channels)."""
    return np.column_stack([np.asarray(ch[s.channel], dtype=np.float64) for s in group.series]) * group.factor


def axis_and_legend(values: np.ndarray, max_lines: int = 6) -> tuple[tuple[float, float], rrb.Corner2D]:
    """The y range that leaves head room for the legend (one row per series) above the data,
    and the top corner whose end of the run holds the lower values: the legend sits off the data.
    ``max_lines``: labelled y grid lines the plot's height takes (:func:`two_labelled_ticks`)."""
    finite = values[np.isfinite(values)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    span = hi - lo if hi > lo else max(abs(hi), 1.0) * 0.1
    head = min(0.06 + 0.085 * values.shape[1], 0.55) if values.shape[1] > 1 else 0.08   # ~18 px a legend row
    n = values.shape[0]
    first, last = values[: max(n // 4, 1)], values[-max(n // 4, 1):]

    def top(v):
        v = v[np.isfinite(v)]
        return float(v.max()) if v.size else lo

    corner = rrb.Corner2D.RightTop if top(last) <= top(first) else rrb.Corner2D.LeftTop
    return two_labelled_ticks(lo - 0.06 * span, hi + head * span / (1.0 - head), max_lines), corner


def two_labelled_ticks(lo: float, hi: float, max_lines: int = 6) -> tuple[float, float]:
    """``(lo, hi)`` widened, if need be, to hold two labelled grid lines. The viewer's y grid
    steps in powers of ten and labels a step only when its lines are some 20 px apart: at most
    ``max_lines`` on a plot ~120 px high (five plots stacked at 1080 px). On such a plot a span
    of 1.4 gets one label ("0") from the 1-steps and none from the 0.1-steps (14 lines);
    widened to -0.65 .. 1 it gets two, 0 and 1."""
    step = 10.0 ** (math.floor(math.log10(hi - lo)) - 1)
    while (hi - lo) / step > max_lines:
        step *= 10.0
    first, last = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
    if last - first >= 1:
        return lo, hi
    pad = 0.05 * step            # a line on the very edge gets no label: keep it inside
    if last < first:             # no line inside: one on each side
        wide = math.floor(lo / step) * step - pad, math.ceil(hi / step) * step + pad
    else:
        down, up = lo - (first - 1) * step, (last + 1) * step - hi     # to the next line below / above
        wide = ((first - 1) * step - pad, hi) if down <= up else (lo, (last + 1) * step + pad)
    # squeezing the data into less than 60 % of the plot for a second label is not worth it
    return wide if wide[1] - wide[0] <= (hi - lo) / 0.6 else (lo, hi)


def log_group(rec: rr.RecordingStream, group: PlotGroup, time_col: rr.TimeColumn,
              ch: Mapping[str, np.ndarray], values: np.ndarray | None = None) -> None:
    """One plot: its series' names and colours (static), all samples in one column send."""
    values = group_values(group, ch) if values is None else values
    k = values.shape[1]
    rec.log(group.entity, rr.SeriesLines(names=[s.label for s in group.series],
                                         colors=[s.colour for s in group.series], widths=[1.5] * k),
            static=True, strict=True)
    rec.send_columns(group.entity, indexes=[time_col],
                     columns=rr.Scalars.columns(scalars=values.reshape(-1)).partition([k] * values.shape[0]),
                     strict=True)


def estimate_colours(estimates) -> dict[str, tuple[int, int, int]]:
    """A colour per estimate channel, by its estimator id: the same estimator has the same
    colour over every truth channel it estimates."""
    ids = sorted({e.split(".")[1] for e in estimates if e.count(".") >= 2})
    by_id = {pid: ESTIMATE_COLOURS[i % len(ESTIMATE_COLOURS)] for i, pid in enumerate(ids)}
    return {e: by_id.get(e.split(".")[1], ESTIMATE_COLOURS[0]) for e in estimates}
