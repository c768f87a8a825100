"""The ECU's planar pose: world x, y [m] and heading psi [rad] from GNSS fixes fused with dead
reckoning (speed estimate, gyro yaw rate), an extended Kalman filter over x = [X, Y, psi, b, dv]
(the pose, the gyro's yaw-rate bias b [rad/s] and the speed estimate's error dv [m/s]).

Process over dt with the inputs u = (vx, vy, r) (the speed estimate, the body lateral velocity
the latest GNSS fix measured, the gyro yaw rate), midpoint heading m = psi + (r - b) dt / 2::

    X+ = X + ((vx + dv) cos m - vy sin m) dt
    Y+ = Y + ((vx + dv) sin m + vy cos m) dt                                   (P1)
    psi+ = psi + (r - b) dt,   b+ = b,   dv+ = dv

    F = df/dx,  G = df/du,  Q = G diag(q_vx^2, q_vy^2, q_r^2) G' + diag(0, 0, 0, q_b^2, q_dv^2) dt   (P2)

(q_*: the inputs' white errors; the held vy's change between fixes enters this way, so the
uncertainty grows with the distance driven, not by a fixed walk.) b and dv are why the pose
needs more than [X, Y, psi]: measured on the no-fault DLC, the production gyro's 0.001 rad/s
bias turned the heading 0.2 deg off within 3 s and the speed estimate's +0.1 m/s in the
turns moved x 0.15 m off in 2 s, both of which the filter then read as GNSS outliers.

Measurement, a fix (x, y, heading, world velocity) of the truth at ``sensors.sample_time("gnss")``
(the receiver's latency before it)::

    z = [X, Y, psi, u_fwd],   h(x) = [X, Y, psi, vx(t_f) + dv]                   (P3)
    R = diag(s_p^2, s_p^2, s_h^2, s_v^2)

u_fwd the fix's velocity along its heading, vx(t_f) the speed estimate the filter
dead-reckoned with at the fix time; the heading innovation wrapped to (-pi, pi]. The
latency is handled exactly: the filter keeps its posteriors and inputs of the last
``history`` seconds; a fix measured at t_f goes back to the posterior just before t_f, is
predicted to t_f, updated (P3, filterpy's EKF), and the stored inputs re-propagate it to now
(P1-P2). A fix whose normalised innovation exceeds ``gate`` (multipath) is rejected, unless
``reacquire_fixes`` in a row are (then the estimate has drifted: it restarts at the fix).

vy: body lateral velocity of the latest fix, its world velocity turned into the body frame
by its heading (the GNSS course minus heading, as the plant's path-following driver uses
it), held between fixes (not the tyre-force EKF's sideslip: that one can run away after a
motor fault, notes_wip/README.md; a 0.05 m/s GNSS velocity is the better source). Before the
first fix every output is NaN (``valid`` 0). psi is continuous (not wrapped: it counts the
turns), so that a consumer may difference it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from vehsim.ecu_api import Input, PluginContext, RateOptions, Signal, param

X, Y, PSI, BIAS, DV = range(5)
N = 5


def wrap(angle: float) -> float:
    """``angle`` [rad] wrapped to (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def motion(x: np.ndarray, u: tuple[float, float, float], dt: float) -> np.ndarray:
    """Eq P1: the state (5,) after ``dt`` [s] with u = (vx [m/s], vy [m/s], r [rad/s])."""
    vx, vy, r = u
    v, w = vx + x[DV], r - x[BIAS]
    m = x[PSI] + 0.5 * w * dt
    c, s = math.cos(m), math.sin(m)
    return np.array([x[X] + (v * c - vy * s) * dt, x[Y] + (v * s + vy * c) * dt, x[PSI] + w * dt,
                     x[BIAS], x[DV]])


def motion_jacobians(x: np.ndarray, u: tuple[float, float, float], dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq P2: (F (5, 5) = df/dx, G (5, 3) = df/du) of :func:`motion`."""
    vx, vy, r = u
    v, w = vx + x[DV], r - x[BIAS]
    m = x[PSI] + 0.5 * w * dt
    c, s = math.cos(m), math.sin(m)
    dx_dm, dy_dm = (-v * s - vy * c) * dt, (v * c - vy * s) * dt
    f = np.eye(N)
    f[X, PSI], f[Y, PSI] = dx_dm, dy_dm
    f[X, BIAS], f[Y, BIAS], f[PSI, BIAS] = -0.5 * dt * dx_dm, -0.5 * dt * dy_dm, -dt
    f[X, DV], f[Y, DV] = c * dt, s * dt
    g = np.zeros((N, 3))
    g[X] = [c * dt, -s * dt, 0.5 * dt * dx_dm]
    g[Y] = [s * dt, c * dt, 0.5 * dt * dy_dm]
    g[PSI, 2] = dt
    return f, g


def body_velocity(vx_world: float, vy_world: float, heading: float) -> tuple[float, float]:
    """The body-frame (forward, lateral) velocity [m/s] of a world velocity seen at ``heading`` [rad]."""
    c, s = math.cos(heading), math.sin(heading)
    return c * vx_world + s * vy_world, -s * vx_world + c * vy_world


def _residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = np.array(a - b, dtype=float)          # (4,) or (4, 1): filterpy's column vectors
    d.flat[PSI] = wrap(float(d.flat[PSI]))
    return d


_H = np.zeros((4, N))
_H[0, X], _H[1, Y], _H[2, PSI], _H[3, DV] = 1.0, 1.0, 1.0, 1.0


def _h_jacobian(x, vx_in):
    return _H


def _hx(x, vx_in):
    """Eq P3's h(x) (4, 1)."""
    return np.array([[x[X, 0]], [x[Y, 0]], [x[PSI, 0]], [vx_in + x[DV, 0]]])


class _PoseEkf(ExtendedKalmanFilter):
    """filterpy's EKF with the nonlinear prediction of eq P1 (``u`` = (inputs, dt))."""

    def predict_x(self, u=0):
        inputs, dt = u
        self.x = motion(self.x[:, 0], inputs, dt).reshape(N, 1)


@dataclass(frozen=True, kw_only=True)
class PoseOptions(RateOptions):
    position_noise: float = param(0.02, unit="m", lo=1e-4, hi=100.0, doc="s_p: GNSS position std (receiver data sheet)")
    heading_noise: float = param(0.005, unit="rad", lo=1e-5, hi=1.0, doc="s_h: GNSS heading std")
    velocity_noise: float = param(0.05, unit="m/s", lo=1e-4, hi=10.0, doc="s_v: GNSS velocity std")
    speed_noise: float = param(0.05, unit="m/s", lo=1e-4, hi=10.0, doc="q_vx: white error of the speed estimate")
    lateral_speed_noise: float = param(0.2, unit="m/s", lo=1e-4, hi=10.0,
                                       doc="q_vy: error of the held lateral velocity (it changes between fixes)")
    yaw_rate_noise: float = param(0.002, unit="rad/s", lo=1e-6, hi=1.0, doc="q_r: gyro white noise")
    bias_walk: float = param(2e-4, unit="rad/s/sqrt(s)", lo=0.0, hi=1.0, doc="q_b: gyro bias random walk")
    bias_sigma: float = param(0.003, unit="rad/s", lo=0.0, hi=1.0, doc="initial std of the gyro bias")
    speed_error_walk: float = param(0.05, unit="m/s/sqrt(s)", lo=0.0, hi=10.0,
                                    doc="q_dv: random walk of the speed estimate's error")
    speed_error_sigma: float = param(0.2, unit="m/s", lo=0.0, hi=10.0, doc="initial std of the speed error")
    history: float = param(0.5, unit="s", lo=0.0, hi=5.0,
                           doc="posteriors kept for re-propagation; a fix older than this is used as if now")
    gate: float = param(6.0, unit="-", lo=0.5, hi=1000.0,
                        doc="normalised innovation (sqrt of the NIS, 4 dof) that rejects a fix")
    reacquire_fixes: int = param(5, lo=1, hi=1000, doc="this many fixes rejected in a row: restart at the next")
    lateral_from_gnss: bool = param(True, doc="dead-reckon with the GNSS lateral velocity (else vy = 0)")


class PoseEstimator:
    """GNSS + dead-reckoning EKF over [X, Y, psi, b, dv] with exact latency handling (module docstring)."""

    Options = PoseOptions
    INPUTS = (Input("vx", "m/s", "CG forward speed estimate"),)
    OUTPUTS = (Signal("x", "m", "world x of the CG"), Signal("y", "m", "world y of the CG"),
               Signal("psi", "rad", "heading (continuous, not wrapped)"),
               Signal("gnss_beta", "rad", "sideslip of the latest fix: atan2(vy, vx) in the body frame"))
    SIGNALS = (Signal("x_sigma", "m", "std of x"), Signal("y_sigma", "m", "std of y"),
               Signal("psi_sigma", "rad", "std of psi"), Signal("gyro_bias", "rad/s", "estimated yaw-rate bias b"),
               Signal("speed_error", "m/s", "estimated error of the speed input dv"),
               Signal("valid", "-", "1 once a fix has started it"),
               Signal("innovation", "-", "normalised innovation of the latest fix"),
               Signal("rejected", "-", "fixes rejected in a row"),
               Signal("fix_age", "s", "now minus the time the latest fix measured"))

    def __init__(self, options: PoseOptions = PoseOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        o = self.options
        self._r = np.diag([o.position_noise ** 2, o.position_noise ** 2, o.heading_noise ** 2, o.velocity_noise ** 2])
        self._q_inputs = np.diag([o.speed_noise ** 2, o.lateral_speed_noise ** 2, o.yaw_rate_noise ** 2])
        self._q_walk = np.diag([0.0, 0.0, 0.0, o.bias_walk ** 2, o.speed_error_walk ** 2])
        self._p0 = np.diag([o.position_noise ** 2, o.position_noise ** 2, o.heading_noise ** 2,
                            o.bias_sigma ** 2, o.speed_error_sigma ** 2])
        self._kf = _PoseEkf(dim_x=N, dim_z=4)
        self._keep = max(int(round(o.history / ctx.period)) + 2, 2)
        self._hist: list[tuple[float, np.ndarray, np.ndarray, tuple]] = []   # (t, x, P, u into t)
        self._fix_time = -math.inf
        self._vy_fix = 0.0
        self._beta_fix = math.nan
        self._rejected = 0
        self._nis = math.nan

    # ---- filter steps ----------------------------------------------------------------------
    def _predict(self, u: tuple, dt: float) -> None:
        """Eqs P1-P2 over ``dt`` [s] (nothing for dt <= 0)."""
        if dt <= 0.0:
            return
        kf = self._kf
        f, g = motion_jacobians(kf.x[:, 0], u, dt)
        kf.F, kf.Q = f, g @ self._q_inputs @ g.T + self._q_walk * dt
        kf.predict(u=(u, dt))

    def _start(self, fix, t: float, u: tuple) -> None:
        """(Re)start at ``fix``, brought forward to ``t`` with the inputs ``u``."""
        kf = self._kf
        kf.x = np.array([[fix.x], [fix.y], [fix.heading], [0.0], [0.0]])
        kf.P = self._p0.copy()
        self._predict(u, t - fix.time)
        self._hist = [(t, kf.x.copy(), kf.P.copy(), u)]
        self._rejected = 0

    def _fuse(self, fix, t: float, u: tuple) -> None:
        """Roll back to just before the fix, update (eq P3), re-propagate with the stored inputs."""
        kf, hist = self._kf, self._hist
        k = len(hist) - 1
        while k > 0 and hist[k - 1][0] >= fix.time:
            k -= 1
        # hist[k]: the first posterior at or after the fix; start from the one before it
        # (k == 0: the fix is older than the history, used as if it measured at hist[0])
        base = hist[k] if k == 0 else hist[k - 1]
        lead = max(fix.time - base[0], 0.0)
        kf.x, kf.P = base[1].copy(), base[2].copy()
        u_fix = hist[k][3]
        self._predict(u_fix, lead)
        fwd, _ = body_velocity(fix.vx, fix.vy, fix.heading)
        z = np.array([[fix.x], [fix.y], [fix.heading], [fwd]])
        innov = _residual(z, _hx(kf.x, u_fix[0]))[:, 0]
        s = _H @ kf.P @ _H.T + self._r
        self._nis = math.sqrt(max(float(innov @ np.linalg.solve(s, innov)), 0.0))
        if self._nis > self.options.gate:
            self._rejected += 1
            if self._rejected < self.options.reacquire_fixes:
                kf.x, kf.P = hist[-1][1].copy(), hist[-1][2].copy()
            else:                                    # fix after fix disagrees: restart at it
                self._start(fix, t, u)
            return
        self._rejected = 0
        kf.update(z, _h_jacobian, _hx, R=self._r, args=(u_fix[0],), hx_args=(u_fix[0],), residual=_residual)
        t_now = base[0] + lead
        for j in range(k, len(hist)):                # re-propagate and rewrite the history
            tj, _, _, uj = hist[j]
            self._predict(uj, tj - t_now)
            t_now = tj
            hist[j] = (tj, kf.x.copy(), kf.P.copy(), uj)

    # ---- the plug-in -----------------------------------------------------------------------
    def update(self, t, sensors, inputs, last_command):
        o, kf = self.options, self._kf
        fix = sensors.gnss
        new_fix = fix is not None and fix.time > self._fix_time
        if new_fix:
            fwd, self._vy_fix = body_velocity(fix.vx, fix.vy, fix.heading)
            self._beta_fix = math.atan2(self._vy_fix, fwd) if math.hypot(fix.vx, fix.vy) > 2.0 else 0.0
        vx = inputs["vx"]
        if not math.isfinite(vx):
            vx = math.hypot(fix.vx, fix.vy) if fix is not None else 0.0
        u = (vx, self._vy_fix if o.lateral_from_gnss else 0.0, sensors.yaw_rate)
        if not self._hist:
            if not new_fix:
                return self._outputs(t, fix, valid=False)
            self._fix_time = fix.time
            self._start(fix, t, u)
            return self._outputs(t, fix, valid=True)
        self._predict(u, t - self._hist[-1][0])
        self._hist.append((t, kf.x.copy(), kf.P.copy(), u))
        if len(self._hist) > self._keep:
            del self._hist[0]
        if new_fix:
            self._fix_time = fix.time
            self._fuse(fix, t, u)
        return self._outputs(t, fix, valid=True)

    def _outputs(self, t, fix, valid: bool) -> dict:
        nan = math.nan
        age = t - fix.time if fix is not None else nan
        if not valid:
            return {"x": nan, "y": nan, "psi": nan, "gnss_beta": nan, "x_sigma": nan, "y_sigma": nan,
                    "psi_sigma": nan, "gyro_bias": nan, "speed_error": nan, "valid": 0.0, "innovation": nan,
                    "rejected": 0.0, "fix_age": age}
        x, p = self._kf.x[:, 0], self._kf.P
        sig = np.sqrt(np.maximum(np.diag(p), 0.0))
        return {"x": float(x[X]), "y": float(x[Y]), "psi": float(x[PSI]), "gnss_beta": self._beta_fix,
                "x_sigma": float(sig[X]), "y_sigma": float(sig[Y]), "psi_sigma": float(sig[PSI]),
                "gyro_bias": float(x[BIAS]), "speed_error": float(x[DV]), "valid": 1.0,
                "innovation": self._nis, "rejected": float(self._rejected), "fix_age": age}
