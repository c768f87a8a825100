"""Seed 000's torque allocation by minimum tyre workload (eqs 43-46), as pure functions.

Wheel torques T (4,) [N m], order fl fr rl rr, minimise the weighted squared workload

    J = sum_i c_i T_i^2 / (mu_i Fz_i R)^2                                        (43)

subject to the total torque and the additional yaw moment

    T_1 + T_2 + T_3 + T_4 = T_req                                                (44)
    B_f cos(delta_f) / (2 R) (-T_1 + T_2) + B_r cos(delta_r) / (2 R) (-T_3 + T_4) = dM   (45)

and the bounds |T_i| <= min(mu_i Fz_i R, T_motor,max) (46; motoring and regenerative motor
limits may differ, and a wheel without a motor has none). Without active bounds the seed
solves it analytically by eliminating two torques with eqs 44-45; the same minimum is the
closed form T = W^-1 A' (A W^-1 A')^-1 b of the equality-constrained quadratic
(:func:`analytic_allocation`). With bounds it is a QP, solved by OSQP: set up once and
updated per call (:class:`WorkloadQP`), and through qpsolvers afresh (:func:`qp_allocation`,
the reference it is tested against). A demand the bounds cannot meet degrades in a stated order
(:func:`allocate`): one of the two demands gives way to the nearest achievable value (an LP
over the bounds and the other equality), the other is kept; if even that one is out of reach
it is clipped to its own achievable range first.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import osqp
import qpsolvers
from scipy import sparse
from scipy.optimize import linprog

from controllers.common.planar import PlanarParams, lateral_acceleration, longitudinal_acceleration, wheel_loads
from vehsim.ecu_api import ActuatorCommand, ChassisDemand, Input, PluginContext, RateOptions, Signal, param

TOTAL, YAW = 0, 1                   # rows of the constraint matrix (eqs 44, 45)
WORKLOAD_FLOOR = 1e-3               # (mu Fz R) below this [N m] counts as this: an unloaded wheel


def constraint_matrix(track_front: float, track_rear: float, radius: float, steer_front: float = 0.0,
                      steer_rear: float = 0.0) -> np.ndarray:
    """A (2, 4) of eqs 44-45: A T = [T_req, dM]; tracks [m], radius R [m], steer [rad]."""
    arm_f = track_front * np.cos(steer_front) / (2.0 * radius)
    arm_r = track_rear * np.cos(steer_rear) / (2.0 * radius)
    return np.array([[1.0, 1.0, 1.0, 1.0], [-arm_f, arm_f, -arm_r, arm_r]])


def workload_weights(mu: np.ndarray, fz: np.ndarray, radius: float, c: np.ndarray | float = 1.0) -> np.ndarray:
    """The diagonal of eq 43's quadratic form: c_i / (mu_i Fz_i R)^2 [1/(N m)^2]."""
    capacity = np.maximum(np.asarray(mu, float) * np.maximum(fz, 0.0) * radius, WORKLOAD_FLOOR)
    return np.asarray(c, float) / capacity ** 2


def torque_bounds(mu: np.ndarray, fz: np.ndarray, radius: float, motor_min: np.ndarray,
                  motor_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq 46: (lower, upper) (4,) [N m], the friction limit mu Fz R within the motor envelope
    [motor_min <= 0 <= motor_max] (0 for a wheel without a motor)."""
    grip = np.asarray(mu, float) * np.maximum(fz, 0.0) * radius
    return np.maximum(-grip, motor_min), np.minimum(grip, motor_max)


def analytic_allocation(t_req: float, dm: float, weights: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The minimum of eq 43 under eqs 44-45 without bounds: T = W^-1 A' (A W^-1 A')^-1 b."""
    w_inv = 1.0 / np.asarray(weights, float)
    aw = a * w_inv
    return w_inv * (a.T @ np.linalg.solve(aw @ a.T, np.array([t_req, dm])))


class WorkloadQP:
    """Eqs 43-46 as one OSQP problem set up once (sparsity: P diagonal, A the two equality
    rows over the identity of the bounds) and updated per call with the weights, the yaw row's
    arms, the demand and the bounds, warm-started from the previous solution: the form a
    100 Hz allocator can afford. The problem is scaled by the largest weight so that OSQP's
    tolerances mean the same for any car."""

    def __init__(self, eps: float = 1e-9, max_iter: int = 20000):
        a = sparse.csc_matrix(np.vstack([np.ones((2, 4)), np.eye(4)]))
        self._osqp = osqp.OSQP()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            self._osqp.setup(sparse.diags(np.ones(4), format="csc"), np.zeros(4), a, np.full(6, -1.0),
                             np.full(6, 1.0), eps_abs=eps, eps_rel=eps, polishing=True, max_iter=max_iter,
                             verbose=False)

    def solve(self, t_req: float, dm: float, weights: np.ndarray, a: np.ndarray, lower: np.ndarray,
              upper: np.ndarray) -> np.ndarray | None:
        """T (4,) [N m], or None when the bounds cannot meet both equalities."""
        w = np.asarray(weights, float)
        b = np.array([t_req, dm], float)
        # csc data of A column by column: rows 0, 1 (eqs 44, 45) and 2 + j (the bound)
        ax = np.column_stack([a[TOTAL], a[YAW], np.ones(4)]).ravel()
        self._osqp.update(Px=2.0 * w / np.max(w), Ax=ax, l=np.r_[b, lower], u=np.r_[b, upper])
        res = self._osqp.solve(raise_error=False)
        return _feasible(res.x if res.info.status_val in _SOLVED else None, a, b, lower, upper)


_SOLVED = (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)


def qp_allocation(t_req: float, dm: float, weights: np.ndarray, a: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray) -> np.ndarray | None:
    """Eqs 43-46 by OSQP through qpsolvers (a fresh problem each call; the reference the
    persistent :class:`WorkloadQP` is tested against); None when infeasible."""
    scale = float(np.max(weights))
    p = sparse.diags(2.0 * np.asarray(weights, float) / scale, format="csc")
    b = np.array([t_req, dm], float)
    with warnings.catch_warnings():      # an infeasible demand is an expected outcome here
        warnings.filterwarnings("ignore", message="OSQP exited with status")
        x = qpsolvers.solve_qp(p, np.zeros(4), A=sparse.csc_matrix(a), b=b,
                               lb=lower, ub=upper, solver="osqp", eps_abs=1e-9, eps_rel=1e-9, polishing=True,
                               max_iter=20000, verbose=False, raise_error=False)
    return _feasible(x, a, b, lower, upper)


def _feasible(x: np.ndarray | None, a: np.ndarray, b: np.ndarray, lower: np.ndarray,
              upper: np.ndarray) -> np.ndarray | None:
    """A solver's T clipped to its bounds when it meets eqs 44-46 (1e-3 N m), else None: an
    infeasible demand's "solution" is the solver's last iterate, not an allocation."""
    if x is None or not np.all(np.isfinite(x)):
        return None
    if not (np.allclose(a @ x, b, rtol=1e-6, atol=1e-3) and np.all(x >= lower - 1e-3) and np.all(x <= upper + 1e-3)):
        return None
    return np.clip(x, lower, upper)


def achievable_range(a: np.ndarray, lower: np.ndarray, upper: np.ndarray, row: int,
                     fixed: float | None = None) -> tuple[float, float, np.ndarray, np.ndarray]:
    """(min, max, T at the min, T at the max) of row ``row`` of A T over the box [lower,
    upper], with the other row held at ``fixed`` (None: free). An LP each way (scipy's HiGHS);
    NaN and empty points if ``fixed`` itself is out of reach."""
    other = 1 - row
    eq = (a[other:other + 1], [fixed]) if fixed is not None else (None, None)
    values, points = [], []
    for sign in (1.0, -1.0):
        res = linprog(sign * a[row], A_eq=eq[0], b_eq=eq[1], bounds=list(zip(lower, upper)), method="highs")
        if not res.success:
            return float("nan"), float("nan"), np.empty(0), np.empty(0)
        values.append(float(a[row] @ res.x))
        points.append(np.clip(res.x, lower, upper))
    return values[0], values[1], points[0], points[1]


@dataclass(frozen=True)
class Allocation:
    """What :func:`allocate` did: the torques [N m] (4,), the total torque and yaw moment it
    achieves, whether a demand gave way (``degraded``: 0 none, 1 the one ``gives_way`` names,
    2 both) and whether the bounds were active."""

    torque: np.ndarray
    total: float
    yaw_moment: float
    degraded: int
    bounded: bool


def allocate(t_req: float, dm: float, weights: np.ndarray, a: np.ndarray, lower: np.ndarray, upper: np.ndarray,
             gives_way: str = "yaw_moment", qp: WorkloadQP | None = None) -> Allocation:
    """Eqs 43-46 with the degradation order of the module docstring; ``gives_way``:
    "yaw_moment" (the total torque is kept, the yaw moment reduced to what the bounds allow)
    or "total_torque" (the other way round); ``qp``: the persistent solver of the caller."""
    qp = qp if qp is not None else WorkloadQP()
    unbounded = analytic_allocation(t_req, dm, weights, a)
    if np.all(unbounded >= lower) and np.all(unbounded <= upper):
        return Allocation(unbounded, t_req, dm, 0, False)
    x = qp.solve(t_req, dm, weights, a, lower, upper)
    if x is not None:
        return Allocation(x, t_req, dm, 0, True)
    demand = np.array([t_req, dm], float)
    keep, give = (TOTAL, YAW) if gives_way == "yaw_moment" else (YAW, TOTAL)
    lo, hi, _, _ = achievable_range(a, lower, upper, keep)
    degraded = 1
    if not lo <= demand[keep] <= hi:
        demand[keep] = min(max(demand[keep], lo), hi)
        degraded = 2
    lo, hi, at_lo, at_hi = achievable_range(a, lower, upper, give, fixed=demand[keep])
    demand[give] = min(max(demand[give], lo), hi)
    x = qp.solve(demand[0], demand[1], weights, a, lower, upper)
    if x is None:       # the demand is now on the edge of the feasible set: the LP's vertex
        x = at_hi if demand[give] >= hi else at_lo
    return Allocation(x, float(a[TOTAL] @ x), float(a[YAW] @ x), degraded, True)


# ---- the plug-in ---------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class WorkloadOptions(RateOptions):
    gives_way: str = param("yaw_moment", choices=("yaw_moment", "total_torque"),
                           doc="which demand is reduced first when the bounds cannot meet both")
    weight_front: float = param(1.0, lo=0.0, lo_open=True, hi=100.0, doc="eq 43's c_i of the front wheels")
    weight_rear: float = param(1.0, lo=0.0, lo_open=True, hi=100.0, doc="eq 43's c_i of the rear wheels")


class WorkloadAllocation:
    """Chassis demand -> wheel torques of minimum tyre workload (seed 000 eqs 43-46).

    T_req = Fx R and dM from the upper layer; the loads Fz from the measured, pitch- and
    roll-corrected accelerations (eq 5), mu per wheel from a friction estimator (``mu``
    input) or the calibration (:meth:`Calibration.friction`: ``[ecu] road_mu``, else 1);
    bounds: the friction limit within the motor envelope and the demand's per-wheel bounds. The driver's brake pressure goes to all four wheels and the
    steer angles pass through, as in :class:`controllers.allocation.even.EvenAllocation`."""

    Options = WorkloadOptions
    INPUTS = (Input("mu", "-", "road friction under each wheel", per_wheel=True, optional=True),)
    SIGNALS = (Signal("total_achieved", "N m", "total torque the allocation achieves"),
               Signal("yaw_moment_achieved", "N m", "yaw moment the allocation achieves"),
               Signal("degraded", "-", "0: both demands met, 1: one gave way, 2: both"),
               Signal("bounded", "-", "1 when a bound was active (the QP solved it)"),
               Signal("workload", "-", "each wheel's |T| / (mu Fz R)", per_wheel=True))
    ACCEPTS = (ChassisDemand,)
    PRODUCES = ActuatorCommand

    def __init__(self, options: WorkloadOptions = WorkloadOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        o, v = self.options, ctx.vehicle
        self._planar = PlanarParams.from_calibration(ctx.calibration)
        self._radius = v.wheel.rolling_radius
        driven = v.motor.wheel_mask
        self._motor_max = driven * v.motor.max_torque * v.motor.gear_ratio
        self._motor_min = -driven * v.motor.regen_torque * v.motor.gear_ratio
        self._c = np.array([o.weight_front, o.weight_front, o.weight_rear, o.weight_rear])
        self._qp = WorkloadQP()
        self._friction = ctx.calibration.friction

    def update(self, t, sensors, inputs, upstream: ChassisDemand, demand):
        p = self._planar
        ax = longitudinal_acceleration(sensors.ax, p.pitch_gradient)
        ay = lateral_acceleration(sensors.ay, p.roll_gradient)
        fz = wheel_loads(ax, ay, p)
        mu = self._friction(inputs.get("mu"))
        lower, upper = torque_bounds(mu, fz, self._radius, self._motor_min, self._motor_max)
        lower, upper = np.maximum(lower, upstream.torque_min), np.minimum(upper, upstream.torque_max)
        upper = np.maximum(upper, lower)
        a = constraint_matrix(p.track_front, p.track_rear, self._radius, upstream.steer_front, upstream.steer_rear)
        weights = workload_weights(mu, fz, self._radius, self._c)
        # a wheel without a motor has bounds [0, 0]: its weight only has to be finite
        r = allocate(upstream.fx * self._radius, upstream.mz, weights, a, lower, upper, self.options.gives_way, self._qp)
        log = {"total_achieved": r.total, "yaw_moment_achieved": r.yaw_moment, "degraded": float(r.degraded),
               "bounded": float(r.bounded), "workload": np.abs(r.torque) / np.maximum(mu * fz * self._radius, 1e-9)}
        return ActuatorCommand(torque=r.torque, brake_pressure=np.full(4, upstream.brake_pressure),
                               steer_front=upstream.steer_front, steer_rear=upstream.steer_rear), log
