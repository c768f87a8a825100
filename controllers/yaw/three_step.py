"""Seed 000's nonlinear three-step yaw controller (eqs 33-41) and the inverse tyre model
(eq 42), as pure functions of (state, references, parameters).

The two-degree-of-freedom model with four-wheel steering and torque vectoring (eqs 33-34,
small angles, positive stiffness magnitudes C = -K as in :mod:`controllers.common.bicycle`):

    m vx (dbeta/dt + r) = Fyf + Fyr,      Iz dr/dt = lf Fyf - lr Fyr + dM.

With the rear axle's force set by the 4WS feed-forward (eq 38: the rear steer K_vw delta_f and
the current slip angle), the two equations give the front force and the yaw moment that make
the states follow

    dbeta/dt = dbeta*/dt - Kp_beta e_beta - Ki_beta int e_beta      (eq 39 with e = x - x*)
    dr/dt    = dr*/dt    - Kp_r e_r       - Ki_r int e_r            (eq 40)

split in the seed's three steps: the quasi-steady-state part (dx/dt = 0, e = 0: Fyf = m vx r -
Fyr, dM = lr Fyr - lf Fyf), the reference-dynamics feed-forward (the terms in dbeta*/dt and
dr*/dt) and the PI error feedback (the terms in e). :func:`inverse_tyre_steer` turns the
target axle force into an additional steer angle (eq 42), limited to the slip angle at which
the tyre's force peaks.

:class:`ThreeStepYaw` is the ECU plug-in (layer driver demand -> chassis demand) that composes
the seed's signal flow (section 4.3): reference model (eqs 29-31, beta* = 0) -> 4WS
feed-forward (eq 38) -> three-step law -> inverse tyre model (eq 42) -> the additional yaw
moment, which an allocation layer below (``workload_allocation``, eqs 43-46) turns into wheel
torques. The eq 32 region is looked up online and its excursion recorded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.bicycle import BicycleModel
from controllers.common.filters import FilteredDerivative
from controllers.common.magic_formula import MagicFormula, wheel_sides
from controllers.common.planar import PlanarParams, lateral_acceleration, longitudinal_acceleration, wheel_loads
from controllers.common.reference import YawReference
from vehsim.ecu_api import ChassisDemand, DriverDemand, Input, PluginContext, RateOptions, Signal, param


@dataclass(frozen=True)
class ThreeStepGains:
    """Eqs 39-40: Kp [1/s] and Ki [1/s^2] of the sideslip and yaw-rate error dynamics."""

    kp_beta: float
    ki_beta: float
    kp_yaw: float
    ki_yaw: float


@dataclass(frozen=True)
class ThreeStepOutput:
    """Target front axle force [N] and additional yaw moment [N m], and their three parts
    (quasi-steady state, feed-forward, feedback), each a (front force, yaw moment) pair."""

    front_force: float
    yaw_moment: float
    steady: tuple[float, float]
    feedforward: tuple[float, float]
    feedback: tuple[float, float]


def three_step(beta: float, yaw_rate: float, ref: tuple[float, float], ref_rate: tuple[float, float],
               error_integral: tuple[float, float], rear_force: float, vx: float, p: BicycleModel,
               gains: ThreeStepGains) -> ThreeStepOutput:
    """The control law of the module docstring. ``ref`` = (beta*, r*) [rad, rad/s],
    ``ref_rate`` their time derivatives, ``error_integral`` = (int e_beta, int e_r) [rad s,
    rad], ``rear_force`` Fyr [N], ``vx`` [m/s]."""
    m, iz, lf, lr = p.mass, p.yaw_inertia, p.lf, p.lr
    e_beta, e_yaw = beta - ref[0], yaw_rate - ref[1]
    fb_beta = -gains.kp_beta * e_beta - gains.ki_beta * error_integral[0]
    fb_yaw = -gains.kp_yaw * e_yaw - gains.ki_yaw * error_integral[1]
    # Fyf = m vx (dbeta/dt + r) - Fyr ;  dM = Iz dr/dt - lf Fyf + lr Fyr, split by part
    steady_f = m * vx * yaw_rate - rear_force
    ff_f, fb_f = m * vx * ref_rate[0], m * vx * fb_beta
    steady = (steady_f, lr * rear_force - lf * steady_f)
    feedforward = (ff_f, iz * ref_rate[1] - lf * ff_f)
    feedback = (fb_f, iz * fb_yaw - lf * fb_f)
    return ThreeStepOutput(steady[0] + feedforward[0] + feedback[0], steady[1] + feedforward[1] + feedback[1],
                           steady, feedforward, feedback)


def realisable(front_force: float, yaw_moment: float, front_limit: float, moment_limit: float, lf: float,
               yaw_rate_first: bool = True) -> tuple[float, float]:
    """The law's front force and yaw moment within what the actuators can give: the moment
    within +-``moment_limit`` [N m], the front axle's force within +-``front_limit`` [N].

    ``yaw_rate_first``: a moment beyond its limit moves to the front force (dM / lf), which
    keeps eq 34's yaw balance lf Fyf + dM while the front tyres have room (the sideslip's eq 33
    gives way). Force the front tyres cannot give is not moved to the moment: a front axle at
    its limit means the car is at its lateral limit, where more yaw moment drives the rear
    into saturation too (the spin), so the yaw-rate error is accepted there (understeer is the
    safe failure, as in production stability control). Returns (Fyf [N], dM [N m])."""
    moment = min(max(yaw_moment, -moment_limit), moment_limit)
    force = front_force + (yaw_moment - moment) / lf if yaw_rate_first else front_force
    return min(max(force, -front_limit), front_limit), moment


def inverse_tyre_steer(force: float, alpha_base: float, stiffness: float, alpha_peak: float) -> tuple[float, bool]:
    """Eq 42: the additional steer angle [rad] that moves the axle's slip angle from
    ``alpha_base`` (from the current states, + giving + force) to the one at which the linear
    tyre ``stiffness`` [N/rad] gives ``force`` [N]: atan((F - C alpha_base) / C). The new slip
    angle is kept within +-``alpha_peak`` [rad] (past the force peak more steer gives less
    force); returns (angle, whether that limit cut it)."""
    wanted = math.atan((force - stiffness * alpha_base) / stiffness)
    limited = float(np.clip(alpha_base + wanted, -alpha_peak, alpha_peak)) - alpha_base
    return limited, not math.isclose(limited, wanted, rel_tol=0.0, abs_tol=1e-12)


# ---- the plug-in ---------------------------------------------------------------------------

MU_GRID = np.linspace(0.1, 1.5, 15)     # friction grid of the peak slip-angle table
ALPHA_GRID = np.linspace(0.0, 0.35, 351)  # rad


def peak_slip_angles(tyre: MagicFormula, loads: np.ndarray, side: np.ndarray) -> np.ndarray:
    """(len(MU_GRID), 2): the slip angle [rad] at which the front and rear axles' lateral force
    (ECU Magic Formula, pure slip, at the static ``loads``) peaks, per friction of ``MU_GRID``."""
    alpha = ALPHA_GRID[:, None, None] * np.ones((1, 1, 4))
    fy = tyre.at_load(loads).lateral(-alpha, MU_GRID[None, :, None], side)         # (alpha, mu, wheel)
    axle = np.stack([fy[..., 0] + fy[..., 1], fy[..., 2] + fy[..., 3]], axis=-1)  # (alpha, mu, 2)
    return ALPHA_GRID[np.argmax(axle, axis=0)]


@dataclass(frozen=True, kw_only=True)
class ThreeStepOptions(RateOptions):
    kp_beta: float = param(8.0, unit="1/s", lo=0.0, hi=100.0, doc="eq 39: Kp of the sideslip error")
    ki_beta: float = param(16.0, unit="1/s^2", lo=0.0, hi=1000.0, doc="eq 39: Ki of the sideslip error")
    kp_yaw: float = param(12.0, unit="1/s", lo=0.0, hi=100.0, doc="eq 40: Kp of the yaw-rate error")
    ki_yaw: float = param(36.0, unit="1/s^2", lo=0.0, hi=1000.0, doc="eq 40: Ki of the yaw-rate error")
    four_wheel_steer: bool = param(True, doc="rear steer by eq 38 (False: front steer and torque vectoring only)")
    rate_filter: float = param(0.05, unit="s", lo=0.0, hi=1.0, doc="time constant of the reference and sideslip rates")
    front_steer_limit: float = param(4.0, unit="deg", lo=0.0, hi=15.0, doc="authority of the additional front steer (road wheel)")
    rear_steer_limit: float = param(5.0, unit="deg", lo=0.0, hi=15.0, doc="rear steer limit (road wheel)")
    yaw_moment_limit: float = param(4000.0, unit="N m", lo=0.0, hi=20000.0, doc="limit of the additional yaw moment")
    saturation_priority: str = param("yaw_rate", choices=("yaw_rate", "sideslip"),
                                     doc="when the yaw moment is at its limit: the front force takes the rest of the "
                                         "yaw balance (eq 40 kept, eq 39 given up), or each is clipped alone (realisable)")
    min_speed: float = param(5.0, unit="m/s", lo=0.0, hi=30.0, doc="below this the layer passes the driver's demand on")
    stability_region: bool = param(True, doc="look up the eq 32 region online and record the excursion "
                                             "(the table is built once per calibration: controllers.yaw.stability_region)")


class ThreeStepYaw:
    """Driver demand -> chassis demand by seed 000's three-step controller with 4WS (module doc).

    Inputs: ``vx`` (speed estimate), ``beta`` (sideslip estimate, e.g. ``ekf_tyre_forces``),
    optional per-wheel ``mu`` (friction estimate; else the calibration's, ``Calibration.friction``).
    The yaw rate is the gyro's. Front: the driver's angle plus eq 42's additional angle; rear:
    K_vw(vx) delta_f (eq 38). The rear axle force the law needs is the ECU tyre's at the rear
    slip angle (loads from eq 5); the target front force is kept within the axle's peak and
    eq 42's slip angle within the peak slip angle. The integrals stop while their actuator is
    at its limit (conditional integration, against wind-up).
    """

    Options = ThreeStepOptions
    INPUTS = (Input("vx", "m/s", "longitudinal speed estimate"),
              Input("beta", "rad", "sideslip estimate"),
              Input("mu", "-", "road friction under each wheel", per_wheel=True, optional=True))
    SIGNALS = (Signal("yaw_rate_ref", "rad/s", "eq 31 friction-bounded reference yaw rate"),
               Signal("error_beta", "rad", "eq 41 e_beta = beta - beta*"),
               Signal("error_yaw", "rad/s", "eq 41 e_r = r - r*"),
               Signal("front_force", "N", "target front axle lateral force (after its peak limit)"),
               Signal("rear_force", "N", "rear axle lateral force of the ECU tyre at the rear slip angle"),
               Signal("mz_steady", "N m", "quasi-steady-state part of the yaw moment"),
               Signal("mz_feedforward", "N m", "reference-dynamics feed-forward part of the yaw moment"),
               Signal("mz_feedback", "N m", "PI feedback part of the yaw moment"),
               Signal("steer_add_front", "rad", "eq 42 additional front road-wheel angle"),
               Signal("rear_steer_feedforward", "rad", "eq 38 rear road-wheel angle K_vw delta_f"),
               Signal("saturated", "-", "bit 1: front steer at its limit, bit 2: peak slip angle, bit 4: yaw moment"),
               Signal("region_excess", "rad/s", "eq 32: how far A beta + beta_dot is outside [B1, B2] (0 inside)"))
    ACCEPTS = (DriverDemand,)
    PRODUCES = ChassisDemand

    def __init__(self, options: ThreeStepOptions = ThreeStepOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        o, cal, v = self.options, ctx.calibration, ctx.vehicle
        self._model = BicycleModel.from_calibration(cal)
        self._reference = YawReference.from_bicycle(self._model)
        self._planar = PlanarParams.from_calibration(cal)
        self._tyre = MagicFormula.from_params(cal.tyre.params, v.wheel.mu_test)
        self._side = wheel_sides(cal.tyre.side)
        self._alpha_peak = peak_slip_angles(self._tyre, np.asarray(v.static_wheel_loads, float), self._side)
        self._gains = ThreeStepGains(o.kp_beta, o.ki_beta, o.kp_yaw, o.ki_yaw)
        self._friction, self._radius, self._ratio = cal.friction, v.wheel.rolling_radius, v.steering.ratio
        self._period = ctx.period
        self._ref_rate = FilteredDerivative(o.rate_filter, ctx.period)
        self._beta_rate = FilteredDerivative(o.rate_filter, ctx.period)
        self._integral = np.zeros(2)
        # the rear limit of the calibration's steering; no rear steer on a car without it
        rear = min(o.rear_steer_limit, v.steering.rear_max_angle_deg) if v.steering.rear_steer else 0.0
        self._limits = np.radians([o.front_steer_limit, rear])
        self._four_wheel_steer = o.four_wheel_steer and rear > 0.0
        self._region = None
        if o.stability_region:
            from controllers.yaw.stability_region import cached_table
            self._region = cached_table(cal)

    def update(self, t, sensors, inputs, upstream: DriverDemand, demand):
        delta_f = upstream.steering_wheel_angle / self._ratio
        out = ChassisDemand(fx=upstream.torque / self._radius, steer_front=delta_f, brake_pressure=upstream.brake_pressure)
        vx, beta, r = inputs["vx"], inputs["beta"], sensors.yaw_rate
        mu_wheel = self._friction(inputs.get("mu"))
        mu = float(np.mean(mu_wheel))
        r_ref = float(self._reference(delta_f, max(vx, 0.1), mu))
        r_ref_rate, beta_rate = self._ref_rate(r_ref), self._beta_rate(beta)
        log = dict.fromkeys(("error_beta", "error_yaw", "front_force", "rear_force", "mz_steady", "mz_feedforward",
                             "mz_feedback", "steer_add_front", "rear_steer_feedforward", "saturated", "region_excess"), 0.0)
        log["yaw_rate_ref"] = r_ref
        if self._region is not None:
            a, b1, b2 = self._region.band(vx, delta_f, mu)
            s_band = a * beta + beta_rate
            log["region_excess"] = max(s_band - b2, b1 - s_band, 0.0)
        if not vx >= self.options.min_speed or not np.isfinite(beta):
            self._integral[:] = 0.0
            return out, log
        return self._control(out, log, vx, beta, r, r_ref, r_ref_rate, mu, mu_wheel, delta_f, sensors)

    def _control(self, out, log, vx, beta, r, r_ref, r_ref_rate, mu, mu_wheel, delta_f, sensors):
        o, p, m = self.options, self._planar, self._model
        delta_r = float(np.clip(m.zero_sideslip_rear_steer_gain(vx) * delta_f, -self._limits[1], self._limits[1])) \
            if self._four_wheel_steer else 0.0
        fz = wheel_loads(longitudinal_acceleration(sensors.ax, p.pitch_gradient),
                         lateral_acceleration(sensors.ay, p.roll_gradient), p)
        alpha_r = delta_r - beta + m.lr * r / vx
        peak_f = float(np.interp(mu, MU_GRID, self._alpha_peak[:, 0]))
        # one Magic Formula call: the front wheels at their peak slip angle, the rear at alpha_r
        fy = self._tyre.at_load(fz).lateral(-np.array([peak_f, peak_f, alpha_r, alpha_r]), mu_wheel, self._side)
        rear_force, front_peak = float(fy[2] + fy[3]), float(fy[0] + fy[1])
        law = three_step(beta, r, (0.0, r_ref), (0.0, r_ref_rate), tuple(self._integral), rear_force, vx, m, self._gains)
        first = o.saturation_priority == "yaw_rate"
        front_force, mz = realisable(law.front_force, law.yaw_moment, front_peak, o.yaw_moment_limit, m.lf, first)
        # eq 42 on the front axle
        alpha_f = delta_f - beta - m.lf * r / vx
        add, at_peak = inverse_tyre_steer(front_force, alpha_f, m.c_front, peak_f)
        add_limited = float(np.clip(add, -self._limits[0], self._limits[0]))
        if add_limited != add:          # eq 42 inverted at the limited angle: the force it gives
            front_force = m.c_front * (alpha_f + math.tan(add_limited))
        steer_sat, mz_sat = add_limited != add or at_peak, abs(mz) >= o.yaw_moment_limit
        errors = (beta, r - r_ref)
        for k, saturated in enumerate((steer_sat, mz_sat)):
            if not saturated:                                   # conditional integration
                self._integral[k] += errors[k] * self._period
        log.update(error_beta=beta, error_yaw=r - r_ref, front_force=front_force, rear_force=rear_force,
                   mz_steady=law.steady[1], mz_feedforward=law.feedforward[1], mz_feedback=law.feedback[1],
                   steer_add_front=add_limited, rear_steer_feedforward=delta_r,
                   saturated=float((add_limited != add) + 2 * at_peak + 4 * mz_sat))
        return ChassisDemand(fx=out.fx, mz=mz, steer_front=delta_f + add_limited, steer_rear=delta_r,
                             brake_pressure=out.brake_pressure), log
