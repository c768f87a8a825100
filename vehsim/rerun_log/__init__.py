"""Write one simulation run to a Rerun recording (``run.rrd``), rerun-sdk 0.41.

Everything is sent column-wise (``RecordingStream.send_columns``): one call per
entity for the whole run, never one call per time step, so a 20 s run at 1 kHz
with ~150 channels writes in well under a second.

Entity tree (all 3D data under ``world``, right-handed, z up, metres)::

    world                                 ViewCoordinates RIGHT_HAND_Z_UP (static)
    world/road/patch_<i>                  Mesh3D flat polygon at z = 0, coloured by mu (static)
    world/road/patch_<i>/outline          LineStrips3D outline labelled "mu=..." (static)
    world/trajectory                      LineStrips3D of (x, y, z) over the whole run (static)
    world/extra_paths/<name>              LineStrips3D per extra path (static)
    world/cones                           Points3D of the cone centres on the road (static)
    world/car                             Transform3D columns: CG position + Z-Y-X attitude
    world/car/body                        Boxes3D (static, chassis frame)
    world/car/wheel_<w>                   Transform3D columns: wheel centre + susp_travel, steer about z
    world/car/wheel_<w>/rim               Transform3D columns: spin angle about the axle (y)
    world/car/wheel_<w>/rim/tyre          Cylinders3D (static)
    world/car/wheel_<w>/rim/spokes        LineStrips3D rim + spokes on both faces (static) -> spin visible
    world/car/wheel_<w>/force             Arrows3D columns: tyre force (fx, fy, fz) at the contact patch
    road/legend                           TextDocument (markdown): mu colour map and patch list
    phase_plane/axes (+ /ticks)           LineStrips2D axes, Points2D tick labels (static)
    phase_plane/trajectory                LineStrips2D of (beta, beta_rate) over the whole run (static)
    phase_plane/state                     Points2D columns: (beta, beta_rate) at each time
    phase_plane/band                      LineStrips2D: seed 000 eq 32 boundaries (static, or columns)
    plots/...                             Scalars columns of the truth / wheel / derived channels
    plots/yaw_rate/reference              yaw_rate_ref, under plots/yaw_rate so one view shows both
    sensor/... est/... cmd/... driver/... Scalars columns of the prefixed channels
    plots/other/<name>                    any channel not in the contract (nothing is dropped)

The phase plane is a 2D view: x = beta [rad], y = -PhaseFrame.scale * beta_rate (Rerun's
2D y axis points down and both axes share one scale; the tick labels carry the true values).

:func:`write_study_recording` writes several runs into one file, each under ``runs/<label>/``
(``plots/<channel>``, ``world/trajectory``, ``world/car``, ``phase_plane``), with a blueprint
that overlays them.

Timeline: ``time`` (a duration timeline, seconds).  The default blueprint is stored
in the same file (``RecordingStream.save(path, default_blueprint=...)``).

Modules: :mod:`.run` (``run.rrd``), :mod:`.study` (``study.rrd``), :mod:`.phase` (the phase
plane), :mod:`.blueprint` (layouts), :mod:`.series` (channel -> time-series entity),
:mod:`.geometry` (the drawn car, road triangles, mu colours, quaternions) and :mod:`.stream`
(the recording stream, timeline, entity paths, channel checks).
"""

from vehsim.rerun_log.geometry import WHEELS, CarGeometry, car_geometry, mu_colour
from vehsim.rerun_log.phase import PhaseFrame, phase_frame
from vehsim.rerun_log.run import write_rrd
from vehsim.rerun_log.stream import TIMELINE
from vehsim.rerun_log.study import write_study_recording

__all__ = ["CarGeometry", "PhaseFrame", "TIMELINE", "WHEELS", "car_geometry", "mu_colour", "phase_frame", "write_rrd",
           "write_study_recording"]
