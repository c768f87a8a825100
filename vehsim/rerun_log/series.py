"""The channels as time series: which entity each channel is plotted under (``plots/...``
and the ECU prefixes), its legend (name and unit) and colour, and one column send per series."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import rerun as rr

from vehsim.channels import UNITS
from vehsim.rerun_log.geometry import WHEEL_COLOURS, WHEELS
from vehsim.rerun_log.stream import entity_part

ECU_PREFIXES = ("sensor", "driver", "est", "ctrl", "cmd", "ecu")

# (channel, entity path); legends carry the unit from the channel contract (vehsim.channels),
# because Rerun has no unit field.
_TRUTH_PLOTS: tuple[tuple[str, str], ...] = (
    ("speed", "plots/speed"),
    ("vx", "plots/velocity/vx"),
    ("vy", "plots/velocity/vy"),
    ("vz", "plots/velocity/vz"),
    ("yaw_rate", "plots/yaw_rate"),
    ("yaw_rate_ref", "plots/yaw_rate/reference"),
    ("roll_rate", "plots/body_rates/roll_rate"),
    ("pitch_rate", "plots/body_rates/pitch_rate"),
    ("ay", "plots/lateral_acceleration"),
    ("ax", "plots/longitudinal_acceleration"),
    ("beta", "plots/sideslip"),
    ("beta_rate", "plots/sideslip_rate"),
    ("roll", "plots/attitude/roll"),
    ("pitch", "plots/attitude/pitch"),
    ("yaw", "plots/attitude/yaw"),
    ("x", "plots/position/x"),
    ("y", "plots/position/y"),
    ("z", "plots/position/z"),
)

# per-wheel quantity -> plot group under plots/
_WHEEL_PLOTS: tuple[tuple[str, str], ...] = (
    ("omega", "wheel_speed"),
    ("kappa", "slip_ratio"),
    ("alpha", "slip_angle"),
    ("fx", "tyre_fx"),
    ("fy", "tyre_fy"),
    ("fz", "tyre_fz"),
    ("mz", "tyre_mz"),
    ("mu_road", "mu_road"),
    ("steer", "steer"),
    ("susp_travel", "susp_travel"),
)
_TORQUE_KINDS: tuple[tuple[str, str], ...] = (("torque_cmd", "cmd"), ("torque_motor", "motor"), ("torque_brake", "brake"))
# Fixed colours where two series share a view: measured dark blue, reference / estimate orange.
_SERIES_COLOURS = {"yaw_rate": (31, 119, 180), "yaw_rate_ref": (255, 127, 0)}
ESTIMATE_COLOUR = (255, 127, 0)
# estimators overlaid on one truth channel, in order of their ids (orange first; none of them
# a wheel colour, since per-wheel truths keep theirs)
ESTIMATE_COLOURS = ((255, 127, 0), (148, 103, 189), (140, 86, 75), (227, 119, 194), (188, 189, 34),
                    (23, 190, 207), (127, 127, 127))


def _prefixed_entity(name: str) -> str:
    """'sensor.imu.ax' -> 'sensor/imu/ax' (each part escaped)."""
    return "/".join(entity_part(p) for p in name.split(".") if p)


def _legend(channel: str, units: Mapping[str, str] = {}) -> str:  # noqa: B006 - read only
    unit = UNITS.get(channel) or units.get(channel)
    return f"{channel} [{unit}]" if unit else channel


def estimate_colours(estimates) -> dict[str, tuple[int, int, int]]:
    """A colour per estimate channel, by its estimator id: the same estimator has the same
    colour over every truth channel it estimates."""
    ids = sorted({e.split(".")[1] for e in estimates if e.count(".") >= 2})
    by_id = {pid: ESTIMATE_COLOURS[i % len(ESTIMATE_COLOURS)] for i, pid in enumerate(ids)}
    return {e: by_id.get(e.split(".")[1], ESTIMATE_COLOUR) if e.count(".") >= 2 else ESTIMATE_COLOUR
            for e in estimates}


def scalar_specs(
    ch: Mapping[str, np.ndarray], estimates: set[str] = frozenset(),  # type: ignore[assignment]
    units: Mapping[str, str] = {},  # noqa: B006 - read only
) -> list[tuple[str, str, str, tuple[int, int, int] | None]]:
    """(channel, entity, legend name, colour) for every channel present (except t);
    `estimates` (est.* channels drawn over their truth) get one colour per estimator;
    `units`: the units of the ECU-side channels (``RunResult.units``), for the legends."""
    colour_of = estimate_colours(estimates)
    specs: list[tuple[str, str, str, tuple[int, int, int] | None]] = []
    used: set[str] = {"t"}
    for channel, entity in _TRUTH_PLOTS:
        if channel in ch:
            specs.append((channel, entity, _legend(channel), _SERIES_COLOURS.get(channel)))
            used.add(channel)
    for qty, group in _WHEEL_PLOTS:
        for w in WHEELS:
            channel = f"{qty}_{w}"
            if channel in ch:
                specs.append((channel, f"plots/{group}/{w}", _legend(channel), WHEEL_COLOURS[w]))
                used.add(channel)
    torque_colours = {"cmd": (120, 120, 120), "motor": (31, 119, 180), "brake": (214, 39, 40)}
    for w in WHEELS:
        for qty, kind in _TORQUE_KINDS:
            channel = f"{qty}_{w}"
            if channel in ch:
                specs.append((channel, f"plots/torque/{w}/{kind}", _legend(channel), torque_colours[kind]))
                used.add(channel)
    for channel in sorted(ch):
        if channel in used:
            continue
        prefix = channel.split(".", 1)[0]
        if prefix in ECU_PREFIXES and "." in channel:
            entity = _prefixed_entity(channel)
        else:
            entity = f"plots/other/{entity_part(channel)}"  # off-contract channel: keep it visible
        specs.append((channel, entity, _legend(channel, units), colour_of.get(channel)))
    return specs


def log_series(rec: rr.RecordingStream, entity: str, time_col: rr.TimeColumn, values: np.ndarray,
               label: str, colour: tuple[int, int, int] | None) -> None:
    """One time series: its style (static) and all its samples in one column send."""
    rec.log(entity, rr.SeriesLines(names=label, colors=colour, widths=1.5), static=True, strict=True)
    rec.send_columns(entity, indexes=[time_col], columns=rr.Scalars.columns(scalars=values), strict=True)
