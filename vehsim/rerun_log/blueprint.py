"""The default blueprints stored in the recordings: the single run's layout (3D views on the
left, tabs of plot grids on the right), the panels around every layout and the overview camera.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun.blueprint as rrb

from vehsim.rerun_log.geometry import WHEELS
from vehsim.rerun_log.phase import PhaseFrame, phase_view
from vehsim.rerun_log.stream import TIMELINE

# Blueprint grids: (tab name, [(view name, origin)]) -- views are only created for origins with data.
_VIEW_GROUPS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    (
        "Handling",  # the phase plane is added to this tab (a 2D view)
        (
            ("Yaw rate", "plots/yaw_rate"),
            ("Sideslip", "plots/sideslip"),
            ("Lateral acceleration", "plots/lateral_acceleration"),
            ("Sideslip rate", "plots/sideslip_rate"),
        ),
    ),
    (
        "Vehicle motion",
        (
            ("Speed", "plots/speed"),
            ("Longitudinal acceleration", "plots/longitudinal_acceleration"),
            ("Velocity (chassis)", "plots/velocity"),
            ("Attitude", "plots/attitude"),
            ("Roll / pitch rate", "plots/body_rates"),
            ("Position", "plots/position"),
        ),
    ),
    (
        "Wheels",
        (
            ("Wheel speed", "plots/wheel_speed"),
            ("Slip ratio", "plots/slip_ratio"),
            ("Slip angle", "plots/slip_angle"),
            ("Steer", "plots/steer"),
            ("Suspension travel", "plots/susp_travel"),
            ("Road mu", "plots/mu_road"),
        ),
    ),
    (
        "Tyre forces",
        (
            ("Fx", "plots/tyre_fx"),
            ("Fy", "plots/tyre_fy"),
            ("Fz", "plots/tyre_fz"),
            ("Mz", "plots/tyre_mz"),
        ),
    ),
    ("Torques", tuple((f"Torque {w}", f"plots/torque/{w}") for w in WHEELS)),
)


def run_blueprint(
    plot_entities: Sequence[str],
    *,
    has_legend: bool,
    phase: PhaseFrame | None = None,
    estimates: Sequence[tuple[str, Sequence[str]]] = (),
    overview_eye: rrb.EyeControls3D | None = None,
) -> rrb.Blueprint:
    """3D view (chase cam + overview from above) on the left, tabs of plot grids on the right:
    Handling (yaw rate with its reference, sideslip, ay, sideslip rate, phase plane), vehicle
    motion, wheels, tyre forces, torques, estimates vs truth (`estimates`: view name and the
    entities overlaid), ECU channels."""
    present = set(plot_entities)

    def has_data(origin: str) -> bool:
        return any(e == origin or e.startswith(origin + "/") for e in present)

    def ts_view(origin: str, name: str, contents: Sequence[str] | str = "$origin/**") -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(origin=origin, contents=contents, name=name, plot_legend=rrb.Corner2D.LeftTop)

    tabs: list[rrb.Container] = []
    for tab_name, views in _VIEW_GROUPS:
        ts: list[rrb.View] = [ts_view(o, v) for v, o in views if has_data(o)]
        if tab_name == "Handling" and phase is not None:
            ts.append(phase_view(phase))
        if ts:
            tabs.append(rrb.Grid(*ts, name=tab_name))
    if estimates:
        tabs.append(rrb.Grid(*(ts_view("/", name, [f"+ /{e}" for e in entities])
                               for name, entities in estimates), name="Estimates"))
    ecu = [ts_view(p, p) for p in ("sensor", "driver", "cmd", "ecu", "plots/other") if has_data(p)]
    if ecu:
        tabs.append(rrb.Grid(*ecu, name="ECU channels"))
    # one view per plug-in: its outputs and internal signals (est/<id>, ctrl/<id>)
    plugins = sorted({"/".join(e.split("/")[:2]) for e in present
                      if e.split("/")[0] in ("est", "ctrl") and e.count("/") >= 2})
    if plugins:
        tabs.append(rrb.Grid(*(ts_view(p, p.replace("/", ".")) for p in plugins), name="Plug-ins"))

    scene_contents = ["+ world/**"]
    chase = rrb.Spatial3DView(
        origin="world",
        contents=scene_contents,
        name="Car (follow)",
        eye_controls=rrb.EyeControls3D(tracking_entity="world/car"),
    )
    overview = rrb.Spatial3DView(origin="world", contents=scene_contents, name="Overview", eye_controls=overview_eye)
    left: list[rrb.Container | rrb.View] = [rrb.Tabs(chase, overview, name="3D")]
    if has_legend:
        left.append(rrb.TextDocumentView(origin="road/legend", name="Road mu legend"))
    left_col = rrb.Vertical(*left, row_shares=[4, 1] if has_legend else None)

    root: rrb.Container
    if tabs:
        root = rrb.Horizontal(left_col, rrb.Tabs(*tabs, name="Plots"), column_shares=[2, 3])
    else:
        root = left_col
    return with_panels(root)


def with_panels(root) -> rrb.Blueprint:
    """The blueprint of ``root`` with the time panel open and only our views."""
    return rrb.Blueprint(
        root,
        rrb.TimePanel(timeline=TIMELINE, state="expanded"),
        rrb.SelectionPanel(state="collapsed"),
        auto_views=False,
        auto_layout=False,
    )


def top_eye(x: np.ndarray | None, y: np.ndarray | None) -> rrb.EyeControls3D | None:
    """An eye high above the middle of the x-y extent [m], tilted slightly (an orbit eye looking
    straight down has no defined up); None without positions."""
    if x is None or y is None or x.size == 0:
        return None
    cx, cy = 0.5 * (x.min() + x.max()), 0.5 * (y.min() + y.max())
    height = max(float(np.ptp(x)), float(np.ptp(y)), 20.0)
    return rrb.EyeControls3D(position=(cx, cy - 0.25 * height, height), look_target=(cx, cy, 0.0))

