"""The closed-loop path-following test driver: single-point preview or feedforward-feedback
steering on the course's reference path, from GNSS fixes and dead reckoning."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehsim.config import from_mapping, param
from vehsim.drivers.speed_hold import SpeedHold, SpeedHoldOptions
from vehsim.ecu_api import DriverDemand, PluginContext, SensorFrame
from vehsim.vehicle import GRAVITY


class _SteeringLimiter:
    """Limits a steering-wheel angle demand [rad] to +-max_angle and +-max_rate per period."""

    def __init__(self, max_angle: float, max_rate: float, period: float):
        self.max_angle, self.max_rate, self.period = max_angle, max_rate, period
        self.value = 0.0

    def __call__(self, demand: float) -> float:
        step = self.max_rate * self.period
        v = min(max(demand, self.value - step), self.value + step)
        self.value = min(max(v, -self.max_angle), self.max_angle)
        return self.value


@dataclass(frozen=True, kw_only=True)
class PathFollowOptions(SpeedHoldOptions):
    preview_time: float = param(0.8, unit="s", lo=0.05, hi=5.0,
                                doc="preview distance = max(speed x preview_time, min_preview)")
    min_preview: float = param(4.0, unit="m", lo=0.5, hi=100.0)
    gain: float = param(1.0, lo=0.0, lo_open=True, hi=10.0,
                        doc="multiplies the preview steering law")
    max_angle_deg: float | None = param(None, unit="deg", lo=1.0, hi=1440.0,
                                        doc="steering-wheel limit; default the vehicle's road-wheel "
                                            "limit x steering ratio")
    max_rate_deg_s: float = param(1000.0, unit="deg/s", lo=1.0, hi=1e4, doc="steering-wheel rate limit")
    dead_reckoning: bool = param(True, doc="propagate the pose between GNSS fixes (speed, yaw rate)")
    fix_weight: float = param(0.5, lo=0.0, lo_open=True, hi=1.0,
                              doc="weight of a new GNSS fix against the dead-reckoned pose "
                                  "(1 = reset to the fix; less filters GNSS noise)")
    steer_filter_time: float = param(0.03, unit="s", lo=0.0, hi=1.0,
                                     doc="first-order low-pass time constant on the steering demand")
    law: str = param("pure_pursuit", choices=("pure_pursuit", "feedforward"),
                     doc="steering law (see PathFollowDriver)")
    lookahead: float = param(10.0, unit="m", lo=0.0, hi=100.0,
                             doc="feedforward law: the feedback acts on the lateral error this far "
                                 "ahead along the heading")
    feedback_gain: float = param(0.05, unit="rad/m", lo=0.0, hi=5.0,
                                 doc="feedforward law: road-wheel angle per m of lookahead error")
    understeer_deg_per_g: float = param(0.0, unit="deg/g", lo=-10.0, hi=10.0,
                                        doc="feedforward law: the driver's calibration of the "
                                            "car's understeer gradient (vehsim info)")
    course_filter_time: float = param(0.0, unit="s", lo=0.0, hi=10.0,
                                      doc="feedforward law: low-pass time constant on the GNSS "
                                          "sideslip (course minus heading) it feeds back; a "
                                          "delayed 10 Hz sideslip in a high-gain loop can "
                                          "make it weave")
    release_at_entry: bool = param(False, doc="release the speed hold (throttle) at the first cone "
                                              "(ISO 3888-2: pedal released at the entry)")


def path_heading_curvature(path: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Heading [rad] (unwrapped) and curvature [1/m] at the vertices of a polyline (N, 2) with
    stations ``s`` [m] (central differences; one-sided at the ends)."""
    d = np.gradient(path, s, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    return heading, np.gradient(heading, s)


class PathFollowDriver:
    """Closed-loop single-point preview (pure-pursuit form) on the track's reference path.

    Pose: from the sensor frame only (no truth). The first GNSS fix sets x, y and heading;
    each later fix (brought forward over its latency) is blended into the dead-reckoned pose
    with ``fix_weight``, and sets the course offset (GNSS velocity direction minus heading,
    above 2 m/s); between fixes the pose is dead-reckoned with the speedometer, the gyro yaw
    rate and that course offset.
    Steering laws (road-wheel angle; the steering-wheel angle = ratio x that, low-passed
    (``steer_filter_time``) and limited in angle and rate):

    - ``pure_pursuit``: with the preview point P on the path ``L = max(v T_p, L_min)`` ahead
      of the car's nearest path point, and e its lateral offset in the vehicle frame,
      delta = gain * atan(2 l e / L^2) (l the wheelbase; pure pursuit for gain 1). A ``gain``
      above 1 makes up for understeer and the response lag. It averages the path curvature
      over the preview, so it starts a turn early and cuts corners.
    - ``feedforward`` (Kapania & Gerdes 2015, feedforward-feedback): delta =
      (l + K v^2) kappa(s + v T_p) - k (e + x_la e_psi), the steady-state steer for the path
      curvature kappa a preview time T_p (``preview_time``) ahead (K: the driver's
      ``understeer_deg_per_g``), plus feedback on the lateral error e and heading error
      e_psi (of the course: heading plus the GNSS-measured sideslip) at the nearest path
      point, projected ``lookahead`` x_la ahead (k: ``feedback_gain``). Follows a driveable path (e.g. ``[track] path = "shaped"``)
      without cutting it.

    With ``release_at_entry`` the speed hold stops once the estimated x reaches the first cone.
    Needs ``sensors.gnss.enabled = true`` (checked at reset) and a scenario ``[track]``.
    """

    Options = PathFollowOptions

    def __init__(self, options: PathFollowOptions = PathFollowOptions()):
        self.options = options
        self.rate_hz = options.rate_hz
        self._hold = SpeedHold(options)
        self._path = np.zeros((0, 2))

    @classmethod
    def from_options(cls, options: dict, source=None, where="driver.options") -> "PathFollowDriver":
        return cls(from_mapping(PathFollowOptions, options, source, where))

    def reset(self, ctx: PluginContext) -> None:
        self._hold.reset(ctx)
        if ctx.track is None or ctx.track.path is None or len(ctx.track.path) < 2:
            raise ValueError("path_follow driver needs a reference path: add a [track] table "
                             "(kind = \"iso3888_1\", ...) to the scenario")
        p = np.asarray(ctx.track.path, dtype=float)
        seg = np.hypot(*np.diff(p, axis=0).T)
        keep = np.concatenate([[True], seg > 1e-9])
        self._path = p[keep]
        self._s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(self._path, axis=0).T))])
        self._heading, self._curvature = path_heading_curvature(self._path, self._s)
        cones = ctx.track.cones
        self._release_x = (float(np.min(cones[:, 0])) if self.options.release_at_entry
                           and cones is not None and len(cones) else math.inf)
        self._released = False
        self._wheelbase = ctx.vehicle.wheelbase
        self._ratio = ctx.vehicle.steering.ratio
        o = self.options
        max_angle = (math.radians(o.max_angle_deg) if o.max_angle_deg is not None
                     else math.radians(ctx.vehicle.steering.max_angle_deg) * self._ratio)
        self._limit = _SteeringLimiter(max_angle, math.radians(o.max_rate_deg_s), ctx.period)
        self._period = ctx.period
        self._pose = None            # (x, y, heading) estimate
        self._course_offset = 0.0
        self._course_filtered = 0.0
        self._last_fix = 0.0
        self._fix_time = -math.inf
        self._index = 0
        self._last_t = None
        self._filtered = 0.0

    # pose ------------------------------------------------------------------------------------
    def _propagate(self, x, y, psi, v, r, dt):
        if dt <= 0.0:
            return x, y, psi
        mid = psi + 0.5 * r * dt + self._course_offset
        return x + v * math.cos(mid) * dt, y + v * math.sin(mid) * dt, psi + r * dt

    def _update_pose(self, t: float, sensors: SensorFrame) -> tuple[float, float, float] | None:
        fix = sensors.gnss
        v, r = self._hold.speed(sensors), sensors.yaw_rate
        if fix is None:
            if self._pose is None:       # no fix yet (GNSS latency): hold the wheel straight
                if t > 1.0:
                    raise ValueError("path_follow driver has had no GNSS fix for 1 s: set "
                                     "sensors.gnss.enabled = true")
                return None
        elif fix.time > self._fix_time:
            self._fix_time = fix.time
            speed = math.hypot(fix.vx, fix.vy)
            if speed > 2.0:
                off = math.atan2(fix.vy, fix.vx) - fix.heading
                self._course_offset = math.atan2(math.sin(off), math.cos(off))
            else:
                self._course_offset = 0.0
            tc = self.options.course_filter_time
            a = 1.0 if tc <= 0.0 else 1.0 - math.exp(-max(fix.time - self._last_fix, 0.0) / tc)
            self._course_filtered += a * (self._course_offset - self._course_filtered)
            self._last_fix = fix.time
            pose = (fix.x, fix.y, fix.heading)
            if self.options.dead_reckoning:      # bridge the fix latency
                pose = self._propagate(*pose, v, r, t - fix.time)
            if self._pose is not None and self.options.dead_reckoning:
                # complementary blend of the fix into the dead-reckoned pose
                old = self._propagate(*self._pose, v, r, t - self._last_t)
                w = self.options.fix_weight
                dpsi = math.atan2(math.sin(pose[2] - old[2]), math.cos(pose[2] - old[2]))
                pose = (old[0] + w * (pose[0] - old[0]), old[1] + w * (pose[1] - old[1]),
                        old[2] + w * dpsi)
            self._pose, self._last_t = pose, t
            return self._pose
        if self._pose is not None and self.options.dead_reckoning and self._last_t is not None:
            self._pose = self._propagate(*self._pose, v, r, t - self._last_t)
        self._last_t = t
        return self._pose

    # path geometry ---------------------------------------------------------------------------
    def _station(self, x: float, y: float) -> float:
        """Station [m] of the nearest path point, searched forward from the last one."""
        p = self._path
        lo = max(self._index - 20, 0)
        hi = min(self._index + 400, len(p) - 1)
        a, b = p[lo:hi], p[lo + 1:hi + 1]
        ab = b - a
        l2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
        u = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / l2, 0.0, 1.0)
        d2 = (a[:, 0] + u * ab[:, 0] - x) ** 2 + (a[:, 1] + u * ab[:, 1] - y) ** 2
        k = int(np.argmin(d2))
        self._index = lo + k
        return float(self._s[lo + k] + u[k] * math.sqrt(l2[k]))

    def _point(self, s: float) -> tuple[float, float]:
        p, st = self._path, self._s
        if s >= st[-1]:   # beyond the end: straight on along the last segment
            d = (p[-1] - p[-2]) / (st[-1] - st[-2])
            return float(p[-1, 0] + d[0] * (s - st[-1])), float(p[-1, 1] + d[1] * (s - st[-1]))
        return float(np.interp(s, st, p[:, 0])), float(np.interp(s, st, p[:, 1]))

    def _pure_pursuit(self, x, y, psi, s, v) -> float:
        o = self.options
        preview = max(v * o.preview_time, o.min_preview)
        px, py = self._point(s + preview)
        dx, dy = px - x, py - y
        lateral = -math.sin(psi) * dx + math.cos(psi) * dy
        return o.gain * math.atan(2.0 * self._wheelbase * lateral / (preview * preview))

    def _feedforward(self, x, y, psi, s, v) -> float:
        o = self.options
        kappa = float(np.interp(s + v * o.preview_time, self._s, self._curvature))
        k_us = math.radians(o.understeer_deg_per_g) / GRAVITY        # rad/(m/s^2)
        px, py = self._point(s)
        path_psi = float(np.interp(s, self._s, self._heading))
        e = -math.sin(path_psi) * (x - px) + math.cos(path_psi) * (y - py)   # + left of the path
        # course (heading + sideslip from GNSS velocity), not heading: at low speed the body
        # points inside the path by about lr x kappa, which is no error
        course = psi + self._course_filtered
        e_psi = math.atan2(math.sin(course - path_psi), math.cos(course - path_psi))
        return ((self._wheelbase + k_us * v * v) * kappa
                - o.feedback_gain * (e + o.lookahead * e_psi))

    def update(self, t: float, sensors: SensorFrame) -> DriverDemand:
        o = self.options
        torque = 0.0 if self._released else self._hold.torque(t, sensors)
        pose = self._update_pose(t, sensors)
        if pose is None:
            return DriverDemand(steering_wheel_angle=self._limit(0.0), torque=torque)
        x, y, psi = pose
        if x >= self._release_x:       # latched: the pedal stays up once released
            self._released, torque = True, 0.0
        v = max(self._hold.speed(sensors), 0.0)
        law = self._feedforward if o.law == "feedforward" else self._pure_pursuit
        delta = law(x, y, psi, self._station(x, y), v)
        tf = o.steer_filter_time
        a = 1.0 if tf <= 0.0 else 1.0 - math.exp(-self._period / tf)
        self._filtered += a * (delta * self._ratio - self._filtered)
        swa = self._limit(self._filtered)
        return DriverDemand(steering_wheel_angle=swa, torque=torque, brake_pressure=0.0)
