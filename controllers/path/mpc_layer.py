"""Seed 003's path-following layer: the LTV-MPC of eqs 10-15 (``controllers.path.ltv_mpc``) on
the course's reference path, with eq 16's P speed controller. DriverDemand -> ChassisDemand.

Each update (``rate_hz``, default 100 Hz):

1. pose from the ECU's estimates (inputs x, y, psi: ``controllers.estimators.pose``), the
   car's station s0 on ``ctx.track.path`` (nearest point, searched forward from the last);
2. the reference of eq 14 in the local path frame at s0 (``controllers.path.preview``, eq R1:
   world Y would be ill-posed on a path not along world x), sampled at the predicted
   stations s0 + vx T i, i = 1 .. Np (T the prediction step);
3. the state of eq 10 for the linearisation: [vy, vx, psi_l, r, X = 0, Y = e] with vx the
   speed estimate, vy = vx tan(beta) from the optional ``beta`` input (0 unbound), r the gyro;
4. ``mpc_step`` (linearise, discretise, condense, QP by OSQP); its first planned steer is the
   road-wheel angle, reached at no more than the steer-rate bound per control period (the
   QP's increments are per prediction step T, the layer may run faster than 1/T). A QP that
   does not solve, or any error in the step, holds the last steer (status 1) and is recorded,
   never raised; the step's compute time is the stack's ``ecu.<id>.compute_us`` (wall clock,
   in ecu_timing.parquet: a timing in the layer's own log would make two runs' columns differ);
5. eq 16: T_p = Kp (v_ref - vx) [N m], the total wheel torque, as fx = T_p / R [N] (R the
   calibration's rolling radius, as ``fault_tolerant`` turns fx back into a torque); Kp = 0
   passes the driver's torque. The brake pressure is the driver's.

The driver's steering is replaced (seed 003's MPC steers); it passes only while the layer is
inactive (no pose yet, or below ``min_speed``: status 2). The MPC model is the ECU
calibration's (mass, yaw inertia, a, b; the tyre's data-sheet cornering stiffness per wheel).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.path.ltv_mpc import MpcBounds, MpcModel, MpcQP, MpcWeights, mpc_step
from controllers.path.preview import PathTable, horizon_stations, local_pose, local_reference, nearest_station
from vehsim.ecu_api import ChassisDemand, DriverDemand, Input, PluginContext, RateOptions, Signal, param

SOLVED, FALLBACK, INACTIVE = 0.0, 1.0, 2.0


@dataclass(frozen=True, kw_only=True)
class LtvMpcOptions(RateOptions):
    horizon: int = param(25, lo=1, hi=200, doc="Np: prediction steps")
    control_horizon: int = param(5, lo=1, hi=50, doc="Nc: free increments (held at zero after)")
    prediction_step: float = param(0.05, unit="s", lo=0.001, hi=1.0, doc="T: the discretisation step of eq 12")
    q_heading: float = param(10.0, unit="1/rad^2", lo=0.0, hi=1e9, doc="eq 14's Q1, heading")
    q_lateral: float = param(100.0, unit="1/m^2", lo=0.0, hi=1e9, doc="eq 14's Q1, lateral position")
    r_increment: float = param(1e3, unit="1/rad^2", lo=0.0, hi=1e12, doc="eq 14's R1 (steer increment)")
    s_steer: float = param(1.0, unit="1/rad^2", lo=0.0, hi=1e12, doc="eq 14's S (steer)")
    rho: float = param(1e5, lo=0.0, hi=1e12, doc="eq 14's rho (relaxation factor)")
    steer_max_deg: float = param(25.0, unit="deg", lo=0.1, hi=60.0, doc="eq 15's steer bound (road wheel)")
    steer_rate_deg_s: float = param(30.0, unit="deg/s", lo=0.1, hi=1000.0, doc="eq 15's increment bound / T")
    e_max: float = param(1.0, unit="m", lo=0.0, hi=100.0, doc="eq 15's soft lateral-error bound")
    speed_kph: float = param(72.0, unit="km/h", lo=0.0, hi=300.0, doc="eq 16's v_ref")
    speed_gain: float = param(1000.0, unit="N m s/m", lo=0.0, hi=1e5,
                              doc="eq 16's Kp: total wheel torque per m/s of speed error (0: the driver's torque)")
    solver_eps: float = param(1e-6, lo=1e-10, hi=1e-2, doc="OSQP's absolute and relative tolerance")
    min_speed: float = param(3.0, unit="m/s", lo=0.5, hi=50.0, doc="below this the driver steers (status 2)")


class LtvMpcPath:
    """LTV-MPC path following (eqs 10-15) + P speed control (eq 16) on ``ctx.track.path``."""

    Options = LtvMpcOptions
    INPUTS = (Input("x", "m", "world x of the CG (pose estimate)"), Input("y", "m", "world y of the CG"),
              Input("psi", "rad", "heading"), Input("vx", "m/s", "speed estimate"),
              Input("beta", "rad", "sideslip estimate (unbound: vy = 0)", optional=True))
    SIGNALS = (Signal("status", "-", "0 solved, 1 fallback (last steer held), 2 inactive (driver steers)"),
               Signal("iterations", "-", "OSQP iterations"),
               Signal("lateral_error", "m", "signed offset from the path, + left"),
               Signal("heading_error", "rad", "heading minus the path's"),
               Signal("station", "m", "the car's station on the path"),
               Signal("relaxation", "-", "eq 14's relaxation factor w"),
               Signal("steer_plan", "rad", "the MPC's first planned steer (before the rate limit)"),
               Signal("preview_heading", "rad", "reference heading at the horizon's end (local frame)"),
               Signal("preview_lateral", "m", "reference lateral position at the horizon's end (local frame)"))
    ACCEPTS = (DriverDemand,)
    PRODUCES = ChassisDemand

    def __init__(self, options: LtvMpcOptions = LtvMpcOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        o = self.options
        if ctx.track is None or ctx.track.path is None or len(ctx.track.path) < 2:
            raise ValueError("LtvMpcPath needs the course's reference path: add a [track] table to the scenario")
        self._path = PathTable.from_points(ctx.track.path)
        self._model = MpcModel.from_calibration(ctx.calibration)
        self._weights = MpcWeights(o.q_heading, o.q_lateral, o.r_increment, o.s_steer, o.rho)
        rate = math.radians(o.steer_rate_deg_s)
        self._bounds = MpcBounds(math.radians(o.steer_max_deg), rate * o.prediction_step, o.e_max)
        self._step_limit = rate * ctx.period
        self._qp = MpcQP(o.control_horizon, o.horizon, eps=o.solver_eps, polishing=False)
        v = ctx.vehicle
        self._radius, self._ratio = v.wheel.rolling_radius, v.steering.ratio
        self._u = 0.0
        self._index: int | None = None

    def update(self, t, sensors, inputs, upstream: DriverDemand, demand):
        o = self.options
        vx = inputs["vx"]
        fx = (upstream.torque if o.speed_gain == 0.0 or not math.isfinite(vx)
              else o.speed_gain * (o.speed_kph / 3.6 - vx)) / self._radius           # eq 16
        pose = (inputs["x"], inputs["y"], inputs["psi"])
        log = {"status": INACTIVE, "iterations": 0.0, "lateral_error": math.nan,
               "heading_error": math.nan, "station": math.nan, "relaxation": 0.0, "steer_plan": math.nan,
               "preview_heading": math.nan, "preview_lateral": math.nan}
        if not (all(map(math.isfinite, pose)) and math.isfinite(vx) and vx >= o.min_speed):
            self._u = upstream.steering_wheel_angle / self._ratio        # the driver steers; hand over smoothly
            return self._demand(self._u, fx, upstream), log
        s0, self._index = nearest_station(self._path, pose[0], pose[1], self._index)
        _, e, psi_l = local_pose(self._path, s0, *pose)
        psi_ref, y_ref = local_reference(self._path, s0, horizon_stations(s0, vx, o.prediction_step, o.horizon))
        beta = inputs.get("beta", 0.0)
        vy = vx * math.tan(beta) if math.isfinite(beta) and abs(beta) < 0.5 else 0.0
        log |= {"lateral_error": e, "heading_error": psi_l, "station": s0,
                "preview_heading": float(psi_ref[-1]), "preview_lateral": float(y_ref[-1])}
        x = np.array([vy, vx, psi_l, sensors.yaw_rate, 0.0, e])
        eta_ref = np.column_stack([psi_ref, y_ref]).ravel()
        try:
            step = mpc_step(x, self._u, eta_ref, self._model, self._weights, self._bounds, o.horizon,
                            o.control_horizon, o.prediction_step, self._qp)
            ok = step.solved and math.isfinite(step.steer)
        except Exception:                         # noqa: BLE001 (any failure: hold, record, go on)
            step, ok = None, False
        if ok:
            log |= {"status": SOLVED, "iterations": float(step.iterations), "relaxation": step.relaxation,
                    "steer_plan": step.steer}
            self._u += float(np.clip(step.steer - self._u, -self._step_limit, self._step_limit))
        else:
            log |= {"status": FALLBACK, "iterations": float(step.iterations) if step is not None else 0.0}
        return self._demand(self._u, fx, upstream), log

    @staticmethod
    def _demand(steer: float, fx: float, upstream: DriverDemand) -> ChassisDemand:
        return ChassisDemand(fx=fx, steer_front=steer, brake_pressure=upstream.brake_pressure)
