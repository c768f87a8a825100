r"""Conventional sliding-mode yaw control with active front steering (AFS) and torque
vectoring (TV): the baseline of seed 000's yaw-stability comparison (section 4.5, "an electric
vehicle with conventional sliding-mode active-front-steering and torque-vectoring control").

The seed names this controller but gives no equations for it; the law below is **designed
here**, in the standard form of the literature: a sliding surface combining the yaw-rate and
sideslip errors (Uematsu & Gerdes, "A comparison of several sliding surfaces for stability
control", AVEC 2002), an equivalent control from the nominal model plus a discontinuous
switching term (Utkin, *Sliding Modes in Control and Optimization*, 1992; Slotine & Li,
*Applied Nonlinear Control*, 1991, ch. 7, also for the boundary layer), and the
constant-plus-proportional reaching law (Gao & Hung, IEEE Trans. Ind. Electron. 40(1), 1993).

Model: seed 000's two-degree-of-freedom model, eqs 33-37, small angles, no rear steer, positive
stiffness magnitudes C = -K (as :mod:`controllers.common.bicycle`):

    m vx (dbeta/dt + r) = Fyf + Fyr,          Iz dr/dt = lf Fyf - lr Fyr + dM       (33, 34)
    Fyf = C_f (delta - beta - lf r / vx),     Fyr = C_r (lr r / vx - beta)          (35-37)

each axle force kept within +-mu Fz (static axle load; ``tyre_saturation``), the friction
bound of a linear tyre. References: r* of eqs 29-31 (``YawReference``, the driver's road-wheel
angle, the friction estimate), beta* = 0 (section 4.1); dr*/dt by a filtered difference.

Surface (one, relative degree one in both inputs), with e_r = r - r*, e_beta = beta - beta*:

    s = e_r - lambda e_beta                                       lambda >= 0 [1/s]

The minus is the stabilising sign in this convention (beta > 0: velocity left of the heading;
r > 0 counterclockwise): in a left turn a spinning car has r > r* and beta < 0, both of
which raise s. On s = 0 the sideslip follows m vx dbeta/dt = Fyf + Fyr - m vx (r* + lambda beta),
which the weight lambda damps even where the rear axle saturates (C_r -> 0); lambda = 0 is pure
yaw-rate tracking. One surface cannot zero both errors: in sliding, e_r = lambda e_beta.

Reaching law and control. With both inputs held at zero the model gives ds/dt = sdot_0
(the drift: eqs 33-34 at the driver's steer, minus dr*/dt - lambda dbeta*/dt). An additional
front steer d_delta and yaw moment dM enter as ds/dt = sdot_0 + b_delta d_delta + dM / Iz,
b_delta = C_f (lf / Iz - lambda / (m vx)). Imposing

    ds/dt = -eta s - k sat(s / phi)           (phi = 0: sgn(s), the conventional law)

needs the corrective yaw moment (the yaw-moment equivalent of both inputs)

    u = Iz (-sdot_0 - eta s - k sat(s / phi))         equivalent + proportional + switching

of which the AFS takes the share w (d_delta = w u / (Iz b_delta), within +-``steer_limit``)
and the TV the rest (dM = u - Iz b_delta d_delta, within +-``yaw_moment_limit``), so a steer at
its limit hands its part to the motors. From s(0) the surface is reached in finite time
t_r = ln(1 + eta |s(0)| / k) / eta (|s(0)| / k at eta = 0) while the switching gain k exceeds
the model's error in ds/dt; at the ECU's period T the sgn law then chatters in a band of about
k T around s = 0 ("quasi-sliding"). That chattering of the discontinuous switch, on the steer
and on the four motor torques, is what the seed reports for this baseline; a boundary layer
phi > 0 makes the law continuous (linear in s inside |s| < phi) at the cost of a residual error
of order phi, the usual fix, here one option.

The law is only as robust as k is large against the model's error: the equivalent control
cancels the model's yaw damping, so on a linear plant whose rear axle is half as stiff as the
model's, k = 0.5 rad/s^2 does not cover the error and the loop diverges (measured at 20 m/s);
the friction bound on the model's axle forces keeps that error bounded near the limit, where a
real axle saturates.

:class:`SlidingModeAfsTv` is the ECU plug-in, a layer driver demand -> chassis demand:
Fx = driver torque / rolling radius, mz = dM, steer_front = driver steer / ratio + d_delta,
no rear steer, the brake pedal passed on; an allocation layer below (``workload_allocation``)
turns mz into wheel torques. Below ``min_speed`` (and before the estimates exist) it passes the
driver's demand on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.bicycle import BicycleModel
from controllers.common.filters import FilteredDerivative
from controllers.common.reference import YawReference
from vehsim.ecu_api import ChassisDemand, DriverDemand, Input, PluginContext, RateOptions, Signal, param

NO_LIMIT = (math.inf, math.inf)


def _clip(x: float, bound: float) -> float:
    """x within +-bound, for scalars (np.clip costs about 5 us a call)."""
    return min(max(x, -bound), bound)


@dataclass(frozen=True)
class SmcGains:
    """The law's parameters: ``reaching`` eta [1/s], ``switching`` k [rad/s^2],
    ``sideslip_weight`` lambda [1/s], ``boundary_layer`` phi [rad/s] (0: sgn), ``steer_share``
    w [-] of the corrective moment given to the AFS, ``steer_limit`` [rad] (road wheel) and
    ``moment_limit`` [N m]."""

    reaching: float
    switching: float
    sideslip_weight: float
    boundary_layer: float = 0.0
    steer_share: float = 0.5
    steer_limit: float = math.radians(3.0)
    moment_limit: float = 3000.0


@dataclass(frozen=True)
class SmcOutput:
    """Additional front road-wheel angle [rad] and yaw moment [N m]; the surface s [rad/s];
    the corrective moment u and its switching part [N m]; ``saturated``: bit 1 steer at its
    limit, bit 2 yaw moment at its limit."""

    steer_add: float
    yaw_moment: float
    surface: float
    corrective: float
    switching: float
    saturated: int


def axle_forces(beta: float, yaw_rate: float, delta_f: float, vx: float, p: BicycleModel,
                limits: tuple[float, float] = NO_LIMIT) -> tuple[float, float]:
    """Eqs 35-37: (Fyf, Fyr) [N] of the linear axles at sideslip ``beta`` [rad], yaw rate [rad/s],
    front road-wheel angle ``delta_f`` [rad] and speed ``vx`` [m/s], each within +-``limits`` [N]."""
    fyf = p.c_front * (delta_f - beta - p.lf * yaw_rate / vx)
    fyr = p.c_rear * (p.lr * yaw_rate / vx - beta)
    return _clip(fyf, limits[0]), _clip(fyr, limits[1])


def model_rates(beta: float, yaw_rate: float, delta_f: float, vx: float, p: BicycleModel,
                limits: tuple[float, float] = NO_LIMIT, yaw_moment: float = 0.0) -> tuple[float, float]:
    """Eqs 33-34: (dbeta/dt [rad/s], dr/dt [rad/s^2]) of the model at the state and inputs."""
    fyf, fyr = axle_forces(beta, yaw_rate, delta_f, vx, p, limits)
    return (fyf + fyr) / (p.mass * vx) - yaw_rate, (p.lf * fyf - p.lr * fyr + yaw_moment) / p.yaw_inertia


def sliding_surface(beta: float, yaw_rate: float, ref: tuple[float, float], sideslip_weight: float) -> float:
    """s = (r - r*) - lambda (beta - beta*) [rad/s]; ``ref`` = (beta*, r*) [rad, rad/s]."""
    return (yaw_rate - ref[1]) - sideslip_weight * (beta - ref[0])


def switching_function(s: float, boundary_layer: float) -> float:
    """sgn(s) (``boundary_layer`` = 0, the conventional discontinuous switch; sgn(0) = 0) or
    the saturation sat(s / phi), continuous, linear inside |s| < phi [rad/s]."""
    s = float(s)
    if boundary_layer <= 0.0:
        return float((s > 0.0) - (s < 0.0))
    return _clip(s / boundary_layer, 1.0)


def steer_effectiveness(vx: float, p: BicycleModel, sideslip_weight: float) -> float:
    """b_delta = d(ds/dt) / d(delta) [1/s^2] of the linear front axle: C_f (lf / Iz - lambda / (m vx))."""
    return p.c_front * (p.lf / p.yaw_inertia - sideslip_weight / (p.mass * vx))


def reaching_time(s0: float, reaching: float, switching: float) -> float:
    """Time [s] in which ds/dt = -eta s - k sgn(s) takes s from ``s0`` to 0: ln(1 + eta |s0| / k) / eta."""
    if reaching <= 0.0:
        return abs(s0) / switching
    return math.log1p(reaching * abs(s0) / switching) / reaching


def smc_law(beta: float, yaw_rate: float, delta_f: float, vx: float, ref: tuple[float, float],
            ref_rate: tuple[float, float], p: BicycleModel, gains: SmcGains,
            limits: tuple[float, float] = NO_LIMIT) -> SmcOutput:
    """The control law of the module docstring at the state (``beta`` [rad], ``yaw_rate``
    [rad/s]), the driver's front road-wheel angle ``delta_f`` [rad] and speed ``vx`` [m/s] (> 0);
    ``ref`` = (beta*, r*), ``ref_rate`` their time derivatives; ``limits``: the axle forces'
    friction bounds [N] of the model."""
    g, lam = gains, gains.sideslip_weight
    s = sliding_surface(beta, yaw_rate, ref, lam)
    beta_dot, r_dot = model_rates(beta, yaw_rate, delta_f, vx, p, limits)
    drift = (r_dot - ref_rate[1]) - lam * (beta_dot - ref_rate[0])          # sdot_0
    switch = -g.switching * switching_function(s, g.boundary_layer)
    iz = p.yaw_inertia
    u = iz * (-drift - g.reaching * s + switch)
    b = steer_effectiveness(vx, p, lam)
    # a steer that no longer turns the car the way s needs (b <= 0) is left out
    wanted = g.steer_share * u / (iz * b) if b > 0.0 else 0.0
    steer = _clip(wanted, g.steer_limit)
    moment_wanted = u - iz * b * steer if b > 0.0 else u
    moment = _clip(moment_wanted, g.moment_limit)
    saturated = int(steer != wanted) + 2 * int(moment != moment_wanted)
    return SmcOutput(steer, moment, s, u, iz * switch, saturated)


# ---- the plug-in ---------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class SmcOptions(RateOptions):
    reaching_gain: float = param(10.0, unit="1/s", lo=0.0, hi=100.0,
                                 doc="eta: proportional term of the reaching law ds/dt = -eta s - k sgn(s)")
    switching_gain: float = param(0.5, unit="rad/s^2", lo=0.0, hi=20.0,
                                  doc="k: switching gain; must exceed the model's error in ds/dt")
    sideslip_weight: float = param(1.0, unit="1/s", lo=0.0, hi=20.0,
                                   doc="lambda of s = e_r - lambda e_beta (0: yaw-rate tracking only)")
    boundary_layer: float = param(0.0, unit="rad/s", lo=0.0, hi=1.0,
                                  doc="phi: 0 = the conventional discontinuous sgn(s); > 0: sat(s / phi)")
    steer_share: float = param(0.5, unit="-", lo=0.0, hi=1.0,
                               doc="share of the corrective yaw moment asked of the AFS (the rest: TV)")
    steer_limit: float = param(3.0, unit="deg", lo=0.0, hi=15.0, doc="authority of the AFS steer (road wheel)")
    yaw_moment_limit: float = param(3000.0, unit="N m", lo=0.0, hi=20000.0, doc="limit of the TV yaw moment")
    tyre_saturation: bool = param(True, doc="the model's axle forces within +-mu Fz (static loads); False: linear")
    rate_filter: float = param(0.05, unit="s", lo=0.0, hi=1.0, doc="time constant of the reference's rate")
    min_speed: float = param(5.0, unit="m/s", lo=0.0, hi=30.0, doc="below this the layer passes the driver's demand on")

    def gains(self) -> SmcGains:
        return SmcGains(self.reaching_gain, self.switching_gain, self.sideslip_weight, self.boundary_layer,
                        self.steer_share, math.radians(self.steer_limit), self.yaw_moment_limit)


class SlidingModeAfsTv:
    """Driver demand -> chassis demand by the sliding-mode AFS + TV law (module docstring).

    Inputs: ``vx`` (speed estimate, e.g. ``kalman_speed``), ``beta`` (sideslip estimate, e.g.
    ``ekf_tyre_forces``), optional per-wheel ``mu`` (friction estimate; else the calibration's,
    :meth:`Calibration.friction`). The yaw rate is the gyro's; the reference takes the driver's
    road-wheel angle (steering-wheel angle / ratio), never the AFS's own addition. The TV yaw
    moment is the output's ``mz`` (recorded with the chassis demand, ``ctrl.<id>.mz``).
    """

    Options = SmcOptions
    INPUTS = (Input("vx", "m/s", "longitudinal speed estimate"),
              Input("beta", "rad", "sideslip estimate"),
              Input("mu", "-", "road friction under each wheel", per_wheel=True, optional=True))
    SIGNALS = (Signal("yaw_rate_ref", "rad/s", "eq 31 friction-bounded reference yaw rate r*"),
               Signal("yaw_rate_ref_rate", "rad/s^2", "dr*/dt, filtered difference"),
               Signal("beta_ref", "rad", "reference sideslip beta* (0, section 4.1)"),
               Signal("surface", "rad/s", "sliding variable s = e_r - lambda e_beta"),
               Signal("corrective", "N m", "corrective yaw moment u (equivalent + proportional + switching)"),
               Signal("switching", "N m", "its switching part -Iz k sgn(s) (or sat(s / phi))"),
               Signal("steer_add", "rad", "additional front road-wheel angle (AFS)"),
               Signal("saturated", "-", "bit 1: steer at its limit, bit 2: yaw moment at its limit"),
               Signal("active", "-", "1 when the law acts (speed and estimates valid)"))
    ACCEPTS = (DriverDemand,)
    PRODUCES = ChassisDemand

    def __init__(self, options: SmcOptions = SmcOptions()):
        self.options, self.rate_hz = options, options.rate_hz
        self._gains = options.gains()

    def reset(self, ctx: PluginContext) -> None:
        cal, v = ctx.calibration, ctx.vehicle
        self._model = BicycleModel.from_calibration(cal)
        self._reference = YawReference.from_bicycle(self._model)
        # static axle loads [N]: the friction bound mu Fz of the model's axle forces
        fz = np.asarray(v.static_wheel_loads, float)
        self._axle_load = (float(fz[0] + fz[1]), float(fz[2] + fz[3]))
        self._friction, self._radius, self._ratio = cal.friction, v.wheel.rolling_radius, v.steering.ratio
        self._mu_calibrated = float(np.mean(cal.friction()))        # without a bound mu input
        self._ref_rate = FilteredDerivative(self.options.rate_filter, ctx.period)

    def update(self, t, sensors, inputs, upstream: DriverDemand, demand):
        delta_f = upstream.steering_wheel_angle / self._ratio
        vx, beta, r = inputs["vx"], inputs["beta"], sensors.yaw_rate
        mu = float(np.mean(self._friction(inputs["mu"]))) if "mu" in inputs else self._mu_calibrated
        # the reference needs a speed: before the speed estimate exists, its bound at 0.1 m/s
        speed = vx if math.isfinite(vx) else 0.0
        r_ref = float(self._reference(delta_f, max(speed, 0.1), mu))
        r_ref_rate = self._ref_rate(r_ref)
        log = {"yaw_rate_ref": r_ref, "yaw_rate_ref_rate": r_ref_rate, "beta_ref": 0.0, "surface": 0.0,
               "corrective": 0.0, "switching": 0.0, "steer_add": 0.0, "saturated": 0.0, "active": 0.0}
        steer_add = mz = 0.0
        if speed >= self.options.min_speed and math.isfinite(beta) and math.isfinite(r):
            limits = (mu * self._axle_load[0], mu * self._axle_load[1]) if self.options.tyre_saturation else NO_LIMIT
            law = smc_law(beta, r, delta_f, vx, (0.0, r_ref), (0.0, r_ref_rate), self._model, self._gains, limits)
            steer_add, mz = law.steer_add, law.yaw_moment
            log.update(surface=law.surface, corrective=law.corrective, switching=law.switching,
                       steer_add=steer_add, saturated=float(law.saturated), active=1.0)
        return ChassisDemand(fx=upstream.torque / self._radius, mz=mz, steer_front=delta_f + steer_add,
                             brake_pressure=upstream.brake_pressure), log
