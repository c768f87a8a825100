"""Seed 003's first-order sliding-mode fault-tolerant yaw controller (eqs 17-22), pure functions.

Sliding variable on the yaw rate and sideslip errors against the references of eqs 5-9:

    s = (r - r_d) + k (beta - beta_d)                                         (17)

With eq 3's yaw balance, ds/dt = [a_f (Fy1 + Fy2) cos delta + d_f (Fy1 - Fy2) sin delta / 2
- b_r (Fy3 + Fy4) + dM + W1(t)] / Iz (eq 19), W1 = Iz [k (dbeta/dt - dbeta_d/dt) - dr_d/dt]
bounded by W1_max. The law cancels the tyre moment and adds the reaching terms:

    dM = -eps1 sgn(s) - k1 s - a_f (Fy1 + Fy2) cos delta + b_r (Fy3 + Fy4)
         - d_f (Fy1 - Fy2) sin delta / 2                                       (20)

so that Iz ds/dt = -eps1 sgn(s) - k1 s + W1 (eq 21): with eps1 > W1_max, s reaches 0 in
finite time T_c <= Iz |s(0)| / (eps1 - W1_max) (eq 22, V = s^2 / 2). The lateral forces are
the ECU's estimates (per wheel, tyre axes, order fl fr rl rr).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.bicycle import BicycleModel
from controllers.common.reference import SideslipReference, YawReference
from vehsim.ecu_api import ChassisDemand, DriverDemand, Input, PluginContext, RateOptions, Signal, param


@dataclass(frozen=True)
class FosmcGains:
    """k [s] (eq 17's sideslip weight: rad/s of yaw rate per rad of sideslip times 1/s),
    eps1 [N m] (the switching gain, > the disturbance bound), k1 [N m s] (the linear term)."""

    sideslip_weight: float
    switching: float
    linear: float


def sliding_variable(yaw_rate: float, beta: float, ref: tuple[float, float], k: float) -> float:
    """Eq 17: s = (r - r_d) + k (beta - beta_d) [rad/s]; ``ref`` = (r_d, beta_d)."""
    return (yaw_rate - ref[0]) + k * (beta - ref[1])


def tyre_yaw_moment(fy: np.ndarray, delta: float, lf: float, lr: float, track_front: float) -> float:
    """The lateral forces' yaw moment of eq 19 [N m]: a_f (Fy1 + Fy2) cos delta + d_f (Fy1 -
    Fy2) sin delta / 2 - b_r (Fy3 + Fy4) (eq 20 subtracts it: the seed's d_f term in eq 19 has
    the opposite sign of eq 20's, read here as the standard one of the sin delta lever)."""
    return (lf * (fy[0] + fy[1]) * math.cos(delta) + track_front * (fy[0] - fy[1]) * math.sin(delta) / 2.0
            - lr * (fy[2] + fy[3]))


def fosmc_moment(s: float, tyre_moment: float, g: FosmcGains) -> float:
    """Eq 20: the additional yaw moment dM [N m]."""
    return -g.switching * np.sign(s) - g.linear * s - tyre_moment


def reaching_time_bound(s0: float, iz: float, switching: float, disturbance: float) -> float:
    """Eq 22: T_c <= Iz |s(0)| / (eps1 - W1_max) [s] (inf when eps1 <= W1_max)."""
    margin = switching - disturbance
    return iz * abs(s0) / margin if margin > 0.0 else math.inf


# ---- the plug-ins: the seed's sliding-mode layer, first or second order -------------------



@dataclass(frozen=True, kw_only=True)
class SlidingYawOptions(RateOptions):
    order: str = param("first", choices=("first", "second"),
                       doc="first: eq 20's sgn law; second: eq 30's super-twisting law with the DOB of eq 39")
    sideslip_weight: float = param(0.5, unit="s", lo=0.0, hi=10.0, doc="eq 17's k")
    switching: float = param(1500.0, unit="N m", lo=0.0, hi=1e5, doc="eq 20's eps1 (first order)")
    linear: float = param(2000.0, unit="N m s", lo=0.0, hi=1e6, doc="eq 20's k1 (first order)")
    beta1: float = param(6.0, unit="(rad/s)^0.5/s", lo=0.0, hi=1e3, doc="eq 30's beta1' (second order, > 2)")
    beta2: float = param(20.0, unit="1/s^2", lo=0.0, hi=1e5, doc="eq 30's beta2' (second order)")
    observer_gain: float = param(20.0, unit="1/s", lo=0.0, hi=1e3, doc="eq 39's l (second order)")
    speed_gain: float = param(0.0, unit="N m s/m", lo=0.0, hi=1e5,
                              doc="eq 16's Kp of the P speed controller (0: the driver's torque passes)")
    speed_kph: float = param(72.0, unit="km/h", lo=0.0, hi=300.0, doc="eq 16's v_ref")
    yaw_moment_limit: float = param(4000.0, unit="N m", lo=0.0, hi=1e5, doc="limit of the additional yaw moment")
    min_speed: float = param(5.0, unit="m/s", lo=0.0, hi=30.0, doc="below this no yaw moment")


class SlidingModeYaw:
    """Seed 003's sliding-mode layer: driver demand -> chassis demand with eq 17's surface on
    the references of eqs 5-9 (friction-bounded yaw rate and sideslip, factor 1), the yaw
    moment of eq 20 (first order) or eqs 30 + 39 (super-twisting with the DOB), and the P
    speed controller of eq 16 (optional). The tyre moment of eq 20 comes from the axle lateral
    forces the ECU estimates (inputs fy_front, fy_rear).

    Upstream a DriverDemand (steer = steering-wheel angle / ratio, torque the driver's) or a
    ChassisDemand (a path-following layer above: its steer_front and fx are taken, this
    layer's moment is added to its mz, its rear steer and torque bounds pass)."""

    Options = SlidingYawOptions
    INPUTS = (Input("vx", "m/s", "speed estimate"), Input("beta", "rad", "sideslip estimate"),
              Input("fy_front", "N", "front axle lateral force estimate"),
              Input("fy_rear", "N", "rear axle lateral force estimate"),
              Input("mu", "-", "road friction under each wheel", per_wheel=True, optional=True))
    SIGNALS = (Signal("yaw_rate_ref", "rad/s", "eqs 5, 7, 8"), Signal("beta_ref", "rad", "eqs 6, 7, 9"),
               Signal("surface", "rad/s", "eq 17's s"), Signal("disturbance", "N m", "the DOB's a1^ / b1 (second order)"))
    ACCEPTS = (DriverDemand, ChassisDemand)
    PRODUCES = ChassisDemand

    def __init__(self, options: SlidingYawOptions = SlidingYawOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        from controllers.yaw.sosmc import DisturbanceObserver, SuperTwisting
        o, v = self.options, ctx.vehicle
        bike = BicycleModel.from_calibration(ctx.calibration)
        self._yaw_ref, self._beta_ref = YawReference.from_bicycle(bike, margin=1.0), SideslipReference.from_bicycle(bike)
        self._iz, self._lf, self._lr = v.mass.yaw_inertia, v.mass.cg_to_front_axle, v.mass.cg_to_rear_axle
        self._radius, self._ratio, self._friction, self._period = (v.wheel.rolling_radius, v.steering.ratio,
                                                                  ctx.calibration.friction, ctx.period)
        self._gains = FosmcGains(o.sideslip_weight, o.switching, o.linear)
        self._st, self._dob = SuperTwisting(o.beta1, o.beta2), DisturbanceObserver(o.observer_gain)
        self._u = 0.0

    def update(self, t, sensors, inputs, upstream: DriverDemand | ChassisDemand, demand):
        o = self.options
        chassis = isinstance(upstream, ChassisDemand)
        delta = upstream.steer_front if chassis else upstream.steering_wheel_angle / self._ratio
        vx, beta = inputs["vx"], inputs["beta"]
        mu = float(np.mean(self._friction(inputs.get("mu"))))
        ref = (float(self._yaw_ref(delta, max(vx, 0.1), mu)), float(self._beta_ref(delta, max(vx, 0.1), mu)))
        s = sliding_variable(sensors.yaw_rate, beta, ref, o.sideslip_weight)
        passed = upstream.fx * self._radius if chassis else upstream.torque
        torque = passed if o.speed_gain == 0.0 else o.speed_gain * (o.speed_kph / 3.6 - vx)   # eq 16
        log = {"yaw_rate_ref": ref[0], "beta_ref": ref[1], "surface": s, "disturbance": 0.0}
        if not (vx >= o.min_speed and np.isfinite(s)):
            self._u = 0.0
            return self._demand(upstream, torque, 0.0, delta), log
        fy = np.array([inputs["fy_front"] / 2, inputs["fy_front"] / 2, inputs["fy_rear"] / 2, inputs["fy_rear"] / 2])
        m_tyre = tyre_yaw_moment(fy, delta, self._lf, self._lr, 0.0)
        if o.order == "first":
            mz = fosmc_moment(s, m_tyre, self._gains)
        else:
            b1 = 1.0 / self._iz
            self._dob.advance(s, b1, self._u, self._period)
            a1 = self._dob.estimate(s)
            mz = self._st.control(s, a1, b1, self._period)
            log["disturbance"] = a1 / b1
        mz = float(np.clip(mz, -o.yaw_moment_limit, o.yaw_moment_limit))
        self._u = mz
        return self._demand(upstream, torque, mz, delta), log

    def _demand(self, upstream, torque: float, mz: float, delta: float) -> ChassisDemand:
        """The chassis demand: this layer's moment added to a ChassisDemand upstream's."""
        if isinstance(upstream, ChassisDemand):
            return ChassisDemand(fx=torque / self._radius, mz=upstream.mz + mz, steer_front=delta,
                                 steer_rear=upstream.steer_rear, brake_pressure=upstream.brake_pressure,
                                 torque_min=upstream.torque_min, torque_max=upstream.torque_max)
        return ChassisDemand(fx=torque / self._radius, mz=mz, steer_front=delta, brake_pressure=upstream.brake_pressure)
