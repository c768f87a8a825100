"""Seed 003's tyre-utilisation, fault-tolerant torque allocation (eqs 23-27), pure functions.

Each motor i delivers eta_i T_i of its command T_i (eta_i in [0, 1] the fault factor: 1
healthy, 0 lost). The chassis demand v = (T_p, dM_z) (eq 24, total torque [N m] and yaw
moment [N m]) is met by the delivered torques through

    v = B T,   B = [[eta_1, eta_2, eta_3, eta_4],
                    [-d_f eta_1 / 2R, d_f eta_2 / 2R, -d_r eta_3 / 2R, d_r eta_4 / 2R]]   (25)

(the seed's garbled B is reconstructed: the left wheels 1, 3 turn the car clockwise, the right
ones counterclockwise, as eq 45 of seed 000). The tyres' utilisation (eq 23, lateral force
omitted: it is not controlled) is minimised in the sum of squares (eq 26) together with the
demand error, weighted (eq 27):

    min  T' H T + (v - B T)' W (v - B T),   H = diag(eta_i^2 / (mu Fz_i R)^2),   W = diag(W_T, W_M)
    (W normalised by what the tyres can give: :func:`objective`)
    s.t. T_min <= T <= T_max

A lost motor (eta_i = 0) has no cost and no effect in eq 27, so its command is undetermined:
a small weight ``REGULARISATION`` on T_i^2 (relative to a healthy wheel's) sets it to zero.
Without active bounds the minimum is T = (H + B'WB)^-1 B'W v (:func:`unconstrained_allocation`);
with them the QP is solved by OSQP (:class:`FaultTolerantQP`, set up once).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import osqp
from scipy import sparse

from controllers.common.planar import PlanarParams, lateral_acceleration, longitudinal_acceleration, wheel_loads
from vehsim.ecu_api import ActuatorCommand, ChassisDemand, Input, PluginContext, RateOptions, Signal, param

REGULARISATION = 1e-6    # the weight of a command's square, relative to the healthy wheels' utilisation


def effectiveness(eta: np.ndarray, track_front: float, track_rear: float, radius: float) -> np.ndarray:
    """B (2, 4) of eq 25 for fault factors ``eta`` (4,), tracks [m] and wheel radius [m]."""
    eta = np.asarray(eta, float)
    arms = np.array([-track_front, track_front, -track_rear, track_rear]) / (2.0 * radius)
    return np.vstack([eta, arms * eta])


def objective(eta: np.ndarray, mu: np.ndarray, fz: np.ndarray, radius: float, b: np.ndarray,
              priority: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(Q (4, 4), the matrix B'W) of eq 27 written as T' Q T - 2 v' W B T + const.

    W = diag(p_T / C_T^2, p_M / C_M^2): the demand errors in units of what the tyres can give
    (C_T = sum mu Fz R, C_M = its yaw moment, |B row 2| times the capacities), ``priority``
    (p_T, p_M) their weight against the utilisation (dimensionless). The seed leaves W's
    scale open; with W in raw (N m)^-2 the problem's condition number reaches 1e7 and OSQP
    needs 20,000 iterations for 2e-3 N m (measured), normalised it is well posed."""
    capacity = np.maximum(np.asarray(mu, float) * np.maximum(fz, 0.0) * radius, 1e-3)
    h = np.asarray(eta, float) ** 2 / capacity ** 2
    # a lost motor's command is set to zero; relative to a healthy wheel's weight, so that Q
    # stays positive definite even when every factor is (believed) zero
    h = h + REGULARISATION * np.max(1.0 / capacity ** 2)
    c_t, c_m = float(np.sum(capacity)), float(np.abs(b[1]) @ capacity / max(np.max(np.abs(b[0])), 1e-9))
    w = np.diag([priority[0] / c_t ** 2, priority[1] / max(c_m, 1e-9) ** 2])
    return np.diag(h) + b.T @ w @ b, b.T @ w


def unconstrained_allocation(v: np.ndarray, q: np.ndarray, btw: np.ndarray) -> np.ndarray:
    """The minimum of eq 27 without bounds: T = Q^-1 B'W v [N m] (4,)."""
    return np.linalg.solve(q, btw @ np.asarray(v, float))


class FaultTolerantQP:
    """Eq 27 with its bounds as one OSQP problem (dense 4 x 4), set up once and updated."""

    def __init__(self, eps: float = 1e-7, max_iter: int = 4000):
        self._osqp = osqp.OSQP()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            self._osqp.setup(sparse.triu(np.ones((4, 4)), format="csc"), np.zeros(4), sparse.eye(4, format="csc"),
                             np.full(4, -1.0), np.full(4, 1.0), eps_abs=eps, eps_rel=eps, polishing=False,
                             max_iter=max_iter, verbose=False)

    def solve(self, v: np.ndarray, q: np.ndarray, btw: np.ndarray, lower: np.ndarray, upper: np.ndarray):
        """T (4,) [N m], or None when OSQP did not solve it."""
        scale = float(np.max(np.abs(q)))
        p = 2.0 * q / scale
        px = np.concatenate([p[: j + 1, j] for j in range(4)])
        self._osqp.update(Px=px, q=-2.0 * (btw @ np.asarray(v, float)) / scale, l=lower, u=upper)
        res = self._osqp.solve(raise_error=False)
        ok = res.info.status_val in (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
        return np.clip(res.x, lower, upper) if ok and res.x is not None and np.all(np.isfinite(res.x)) else None


# ---- the plug-in ---------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class FaultTolerantOptions(RateOptions):
    total_priority: float = param(1e4, lo=0.0, hi=1e9, doc="eq 27's W_T, relative to the tyres' capacity")
    moment_priority: float = param(1e4, lo=0.0, hi=1e9, doc="eq 27's W_dM, relative to the tyres' capacity")
    max_utilisation: float = param(0.8, lo=0.05, hi=1.0,
                                   doc="bound of each wheel's longitudinal force as a share of what its "
                                       "friction ellipse leaves beside the lateral force (1: up to the "
                                       "ellipse); inf-free bounds at mu Fz R otherwise")
    friction_bound: bool = param(True, doc="bound the torques by the friction ellipse (false: the seed's "
                                           "motor limits only)")


class FaultTolerantAllocation:
    """Chassis demand -> wheel torque commands by eq 27 with each motor's fault factor from the
    ``eta`` input (a fault estimator; 1 when unbound), mu per wheel from an estimate or the
    calibration, loads from eq 5; bounds: the motors' limits (eta scales what a command
    delivers, not the command's range) and, with ``friction_bound``, what each tyre's friction
    ellipse leaves beside its lateral force (axle force split by load), times
    ``max_utilisation``. The seed's allocation has the motor limits only: at mu 0.3 with its
    demand weights the QP then asks a front motor for 2 kN where the tyre can give 1.2 kN, the
    wheel spins up and its lateral force is gone (measured on the M4 case); no engineer would
    command a torque the road cannot take."""

    Options = FaultTolerantOptions
    INPUTS = (Input("eta", "-", "motor fault factors", per_wheel=True, optional=True),
              Input("mu", "-", "road friction under each wheel", per_wheel=True, optional=True),
              Input("fy_front", "N", "front axle lateral force (the friction ellipse's share)", optional=True),
              Input("fy_rear", "N", "rear axle lateral force", optional=True))
    SIGNALS = (Signal("total_achieved", "N m", "total delivered torque the allocation expects"),
               Signal("yaw_moment_achieved", "N m", "yaw moment the allocation expects"),
               Signal("bounds_active", "-", "1 when a torque bound was active (OSQP solved it), 0 the closed form"))
    ACCEPTS = (ChassisDemand,)
    PRODUCES = ActuatorCommand

    def __init__(self, options: FaultTolerantOptions = FaultTolerantOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        v = ctx.vehicle
        self._planar = PlanarParams.from_calibration(ctx.calibration)
        self._radius = v.wheel.rolling_radius
        driven = v.motor.wheel_mask
        self._hi = driven * v.motor.max_torque * v.motor.gear_ratio
        self._lo = -driven * v.motor.regen_torque * v.motor.gear_ratio
        self._friction = ctx.calibration.friction
        self._qp = FaultTolerantQP()

    def update(self, t, sensors, inputs, upstream: ChassisDemand, demand):
        p = self._planar
        fz = wheel_loads(longitudinal_acceleration(sensors.ax, p.pitch_gradient),
                         lateral_acceleration(sensors.ay, p.roll_gradient), p)
        eta = inputs.get("eta")
        eta = np.ones(4) if eta is None or not np.all(np.isfinite(eta)) else np.clip(eta, 0.0, 1.0)
        mu = self._friction(inputs.get("mu"))
        b = effectiveness(eta, p.track_front, p.track_rear, self._radius)
        q, btw = objective(eta, mu, fz, self._radius, b, (self.options.total_priority, self.options.moment_priority))
        v = np.array([upstream.fx * self._radius, upstream.mz])
        lo, hi = np.maximum(self._lo, upstream.torque_min), np.minimum(self._hi, upstream.torque_max)
        if self.options.friction_bound:
            grip = self._longitudinal_grip(mu, fz, inputs) * self.options.max_utilisation * self._radius
            lo, hi = np.maximum(lo, -grip), np.minimum(hi, grip)
        hi = np.maximum(hi, lo)
        # The closed form is the QP's solution when it meets the bounds (Q is positive
        # definite: the minimum is unique); OSQP only when a bound is active.
        free = unconstrained_allocation(v, q, btw)
        inside = bool(np.all(free >= lo) and np.all(free <= hi))
        torque = free if inside else self._qp.solve(v, q, btw, lo, hi)
        if torque is None:                      # the closed form, clipped: never no command
            torque = np.clip(free, lo, hi)
        achieved = b @ torque
        return ActuatorCommand(torque=torque, brake_pressure=np.full(4, upstream.brake_pressure),
                               steer_front=upstream.steer_front, steer_rear=upstream.steer_rear), \
            {"total_achieved": float(achieved[0]), "yaw_moment_achieved": float(achieved[1]),
             "bounds_active": 0.0 if inside else 1.0}

    @staticmethod
    def _longitudinal_grip(mu: np.ndarray, fz: np.ndarray, inputs) -> np.ndarray:
        """Per wheel, the longitudinal force [N] the friction ellipse leaves beside the lateral
        force: sqrt((mu Fz)^2 - Fy^2), each axle's force split by load (mu Fz without it)."""
        peak = np.asarray(mu, float) * np.maximum(fz, 0.0)
        fyf, fyr = inputs.get("fy_front"), inputs.get("fy_rear")
        if fyf is None or fyr is None or not (np.isfinite(fyf) and np.isfinite(fyr)):
            return peak
        share = fz / np.maximum(np.repeat([fz[0] + fz[1], fz[2] + fz[3]], 2), 1e-3)
        fy = share * np.array([fyf, fyf, fyr, fyr])
        return np.sqrt(np.maximum(peak ** 2 - fy ** 2, 0.0))
