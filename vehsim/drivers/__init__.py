"""Test drivers (plant side): open-loop profiles, a path follower and a trace replay, each
with the same PI speed hold.

All drivers read the speedometer (mean wheel speed times the nominal rolling radius), not the
true speed, like a human test driver or a robot driver holding speed. Steering is the
steering-wheel angle [rad] in :class:`DriverDemand`; the controller maps it to road-wheel angles.

- ``open_loop`` (:class:`OpenLoopDriver`): steering, torque and brake from
  :class:`~vehsim.profiles.Profile` s (constant, step, ramp, sine, sine_dwell).
- ``path_follow`` (:class:`PathFollowDriver`): closed-loop single-point preview on the
  scenario's reference path (``PluginContext.track.path``), from GNSS fixes plus dead reckoning.
- ``replay`` (:class:`ReplayDriver`): steering (and optionally torque and brake) from a
  recorded trace, a CSV file or a run's ``timeseries.parquet``.
- ``slip_hold`` (:class:`SlipHoldDriver`): a launch rig that holds the driven wheels' slip
  against the test instrumentation's ground speed (GNSS).
"""

from vehsim.drivers.open_loop import OpenLoopDriver, OpenLoopOptions
from vehsim.drivers.path_follow import PathFollowDriver, PathFollowOptions, path_heading_curvature
from vehsim.drivers.replay import ReplayDriver, ReplayOptions
from vehsim.drivers.slip_hold import SlipHoldDriver, SlipHoldOptions
from vehsim.drivers.speed_hold import SpeedHold, SpeedHoldOptions, speedometer

__all__ = ["OpenLoopDriver", "OpenLoopOptions", "PathFollowDriver", "PathFollowOptions", "ReplayDriver",
           "ReplayOptions", "SlipHoldDriver", "SlipHoldOptions", "SpeedHold", "SpeedHoldOptions",
           "path_heading_curvature", "speedometer"]
