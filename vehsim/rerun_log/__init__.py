"""Write runs to Rerun recordings (``run.rrd``, ``study.rrd``), rerun-sdk 0.41.

Everything is sent column-wise (``RecordingStream.send_columns``): one call per entity for the
whole run, never one call per time step; the series of one plot share one entity (a batch of
k scalars per row), so a run with ~150 channels writes ~60 entities.

Entity tree of run.rrd (3D under ``world``, right-handed, z up, metres)::

    world/road/patch_<i>(/outline)        Mesh3D coloured by mu, outline labelled "mu = ..." (static)
    world/course/cones, cone_markers      cone meshes (instanced) + markers of fixed screen size (static)
    world/course/lanes                    the gates' lane lines (static)
    world/course/hit                      Points3D: the cones hit so far, labelled with the time
    world/trajectory                      the CG path on the ground (static)
    world/extra_paths/<name>              reference paths (static)
    world/car                             Transform3D columns: CG position + Z-Y-X attitude
    world/car/body                        Mesh3D body with wheel arches and glass house (static)
    world/car/wheel_<w>(/rim/...)         travel + steer, spin; tyre and spokes
    world/car/wheel_<w>/force             Arrows3D: horizontal tyre force, coloured by mu utilisation
    world/car_marker                      a dot of fixed screen size at the car (overview only)
    world/cameras/chase, top, overview    Pinhole cameras the 3D views take as their eye
    world/events                          labelled markers of the events from their time on
    plots/<group>                         one plot's series (engineering units, legends without unit)
    estimates/<truth>                     truth, estimates and +-1 sigma; estimates/probabilities/<id>
    sensor|driver|cmd|ecu/<unit>, est|ctrl/<id>/<unit>   ECU-side channels by owner and unit
    phase_plane/...                       beta / beta_rate [deg, deg/s] with the eq 32 band
    review/metrics                        TextDocument: status, pass/fail, key figures, events, metrics
    events/<lane>, events/log             StateChange per lane (faults, cones, interventions, run); TextLog

Plotted values are in engineering units (:func:`vehsim.channels.display_unit`); the Parquet
stays SI. Timeline: ``time`` (duration, seconds). The default blueprint (:mod:`.pages`) is
stored in the same file and opens on the run's page (handling, braking, traction, estimation,
controllers).

Modules: :mod:`.run` (``run.rrd``), :mod:`.study` (``study.rrd``), :mod:`.pages` (pages and
layout), :mod:`.series` (channels -> plots), :mod:`.scene` (road, course, car), :mod:`.camera`
(chase, top-down, overview), :mod:`.shapes` (body and cone meshes), :mod:`.report` (result
panel, events), :mod:`.phase` (phase plane), :mod:`.geometry` (car geometry, mu colours,
quaternions) and :mod:`.stream` (the recording stream, timeline, channel checks).
"""

from vehsim.rerun_log.geometry import WHEELS, CarGeometry, car_geometry, mu_colour
from vehsim.rerun_log.phase import PhaseFrame, phase_frame
from vehsim.rerun_log.run import write_rrd
from vehsim.rerun_log.scene import Course
from vehsim.rerun_log.stream import TIMELINE
from vehsim.rerun_log.study import write_study_recording

__all__ = ["CarGeometry", "Course", "PhaseFrame", "TIMELINE", "WHEELS", "car_geometry", "mu_colour", "phase_frame", "write_rrd",
           "write_study_recording"]
