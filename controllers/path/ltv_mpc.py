"""Seed 003's linear time-varying MPC for path following (eqs 10-15), as pure functions.

State x = [vy, vx, psi, r, X, Y] (body lateral and longitudinal velocity [m/s], yaw [rad], yaw
rate [rad/s], world position [m]), input the front road-wheel angle delta [rad]. The
simplified model of eq 10 (linear tyres, small angles, wheel slips zero: the speed is the P
controller's, eq 16), with positive per-tyre stiffnesses C_f, C_r [N/rad] (seed 003 writes
C_cf, C_cr < 0 with the opposite sign of its slip angles):

    m dvy/dt = -m vx r + 2 [C_f (delta - (vy + a r) / vx) + C_r (b r - vy) / vx]
    m dvx/dt =  m vy r - 2 C_f (delta - (vy + a r) / vx) delta
    Iz dr/dt = 2 [a C_f (delta - (vy + a r) / vx) - b C_r (b r - vy) / vx]
    dpsi/dt = r,   dX/dt = vx cos psi - vy sin psi,   dY/dt = vx sin psi + vy cos psi

Steps of the controller (the seed's):

1. linearise at the current state and the last input (eq 11: the model's Jacobian in closed
   form, :func:`jacobian`, tested against central differences), dx/dt = A x + B u + c;
2. discretise by forward Euler, A_d = I + T A, B_d = T B, d = T c (eq 12);
3. augment with the last input so that the decision is the increment (eq 13):
   xi = [x; u_prev], A^ = [[A_d, B_d], [0, 1]], B^ = [B_d; 1], outputs eta = [psi, Y];
4. condense over the horizon (A^, B^ frozen: the LTV step): eta = Psi xi + Theta dU + Gamma,
   dU the Nc increments, held at zero beyond Nc (eq 15);
5. the cost of eq 14, sum |eta - eta_ref|^2_Q + |dU|^2_R + |U|^2_S + rho w^2, as a QP in
   z = [dU, w] with the steer and steer-rate bounds of eq 15 and the relaxation factor w >= 0
   softening a lateral-error bound |Y - Y_ref| <= e_max + w (the seed's w "prevents the
   calculation from being unsolvable").

:func:`unconstrained_solution` is the QP's minimum without bounds (the reference the solvers
are tested against where the bounds are inactive); :class:`MpcQP` solves it with OSQP, set up
once and updated and warm-started each step.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import osqp
from scipy import sparse


VY, VX, PSI, R, X, Y = range(6)        # state slots
N_STATE = 6
OUTPUTS = (PSI, Y)                      # eq 14's tracked outputs: heading, lateral position
MIN_SPEED = 1.0                         # m/s: the slip angles' denominator never below this
STATE_SCALE = np.array([0.1, 1.0, 0.01, 0.01, 1.0, 1.0])


@dataclass(frozen=True)
class MpcModel:
    """m [kg], iz [kg m^2], a, b [m] (CG to the front / rear axle), c_front, c_rear [N/rad]
    (one tyre each, positive magnitudes)."""

    m: float
    iz: float
    a: float
    b: float
    c_front: float
    c_rear: float

    @classmethod
    def from_calibration(cls, cal) -> MpcModel:
        """The ECU's vehicle data and its tyre's data-sheet stiffnesses (fl and rl wheels)."""
        v, c = cal.vehicle, np.asarray(cal.tyre.cornering_stiffness, float)
        return cls(v.mass.total, v.mass.yaw_inertia, v.mass.cg_to_front_axle, v.mass.cg_to_rear_axle,
                   float(c[0]), float(c[2]))


def derivatives(x: np.ndarray, delta: float, p: MpcModel) -> np.ndarray:
    """Eq 10: dx/dt (6,) at state ``x`` (6,) and front road-wheel angle ``delta`` [rad]."""
    vy, vx, psi, r = x[VY], max(x[VX], MIN_SPEED), x[PSI], x[R]
    alpha_f = delta - (vy + p.a * r) / vx
    alpha_r = (p.b * r - vy) / vx
    fyf, fyr = 2.0 * p.c_front * alpha_f, 2.0 * p.c_rear * alpha_r
    return np.array([-vx * r + (fyf + fyr) / p.m,
                     vy * r - fyf * delta / p.m,
                     r,
                     (p.a * fyf - p.b * fyr) / p.iz,
                     x[VX] * np.cos(psi) - vy * np.sin(psi),
                     x[VX] * np.sin(psi) + vy * np.cos(psi)])


def jacobian(x: np.ndarray, delta: float, p: MpcModel) -> np.ndarray:
    """d f / d [x, delta] (6, 7) of eq 10 in closed form (the speed at its floor MIN_SPEED
    counts as constant in the slip angles, as :func:`derivatives` clamps it)."""
    vy, psi, r = x[VY], x[PSI], x[R]
    vx = max(x[VX], MIN_SPEED)
    held = x[VX] > MIN_SPEED                    # d vx_clamped / d vx
    cf, cr = 2.0 * p.c_front, 2.0 * p.c_rear
    fyf = cf * (delta - (vy + p.a * r) / vx)
    # partial derivatives of the axle forces by (vy, vx, r)
    df = cf * np.array([-1.0 / vx, (vy + p.a * r) / vx ** 2 if held else 0.0, -p.a / vx])
    dr = cr * np.array([-1.0 / vx, -(p.b * r - vy) / vx ** 2 if held else 0.0, p.b / vx])
    j = np.zeros((N_STATE, N_STATE + 1))
    j[VY, [VY, VX, R]] = (df + dr) / p.m + np.array([0.0, -r if held else 0.0, -vx])
    j[VY, N_STATE] = cf / p.m
    j[VX, [VY, VX, R]] = -df * delta / p.m + np.array([r, 0.0, vy])
    j[VX, N_STATE] = -(fyf + cf * delta) / p.m
    j[PSI, R] = 1.0
    j[R, [VY, VX, R]] = (p.a * df - p.b * dr) / p.iz
    j[R, N_STATE] = p.a * cf / p.iz
    c, s = np.cos(psi), np.sin(psi)
    j[X, [VY, VX, PSI]] = -s, c, -x[VX] * s - vy * c
    j[Y, [VY, VX, PSI]] = c, s, x[VX] * c - vy * s
    return j


def linearise(x0: np.ndarray, u0: float, p: MpcModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq 11: (A (6, 6), B (6,), c (6,)) with f(x, u) ~ A x + B u + c about (x0, u0)."""
    x0 = np.asarray(x0, float)
    jac = jacobian(x0, u0, p)
    a, b = jac[:, :N_STATE], jac[:, N_STATE]
    return a, b, derivatives(x0, u0, p) - a @ x0 - b * u0


def discretise(a: np.ndarray, b: np.ndarray, c: np.ndarray, period: float):
    """Eq 12 by forward Euler: (A_d, B_d, d) of x(k+1) = A_d x(k) + B_d u(k) + d."""
    return np.eye(a.shape[0]) + period * a, period * b, period * c


def augment(ad: np.ndarray, bd: np.ndarray, d: np.ndarray):
    """Eq 13: the system in xi = [x; u_prev] driven by the increment du:
    (A^ (7, 7), B^ (7,), C^ (7,), Q^ (2, 7)) with xi(k+1) = A^ xi + B^ du + C^, eta = Q^ xi."""
    n = ad.shape[0]
    a_hat = np.zeros((n + 1, n + 1))
    a_hat[:n, :n], a_hat[:n, n], a_hat[n, n] = ad, bd, 1.0
    q_hat = np.zeros((len(OUTPUTS), n + 1))
    q_hat[range(len(OUTPUTS)), OUTPUTS] = 1.0
    return a_hat, np.r_[bd, 1.0], np.r_[d, 0.0], q_hat


def prediction(a_hat, b_hat, c_hat, q_hat, horizon: int, control_horizon: int):
    """Step 4: (Psi (2 Np, 7), Theta (2 Np, Nc), Gamma (2 Np,)) with the stacked outputs of the
    next ``horizon`` steps eta = Psi xi + Theta dU + Gamma (dU: ``control_horizon`` increments,
    zero after)."""
    n_out, n_xi = q_hat.shape
    qa = np.empty((horizon + 1, n_out, n_xi))          # Q^ A^i, i = 0 .. Np
    qa[0] = q_hat
    for i in range(horizon):
        qa[i + 1] = qa[i] @ a_hat
    psi = qa[1:].reshape(horizon * n_out, n_xi)        # eta(k+i) = Q^ A^i xi + ...
    markov = (qa[:-1] @ b_hat).ravel()                 # Q^ A^j B^: theta is block Toeplitz in them
    gamma = np.cumsum(qa[:-1] @ c_hat, axis=0).ravel()  # Q^ sum_{j<i} A^j C^
    theta = np.zeros((horizon * n_out, control_horizon))
    for j in range(control_horizon):                   # column j: the Markov parameters shifted down j steps
        theta[j * n_out:, j] = markov[: (horizon - j) * n_out]
    return psi, theta, gamma


@dataclass(frozen=True)
class MpcWeights:
    """Eq 14's weights: heading and lateral-position errors [1/rad^2, 1/m^2] (Q1), steer
    increment [1/rad^2] (R1), steer [1/rad^2] (S) and the relaxation factor's rho."""

    heading: float = 10.0
    lateral: float = 100.0
    increment: float = 1e3
    steer: float = 1.0
    relaxation: float = 1e5


@dataclass(frozen=True)
class MpcBounds:
    """Eq 15's bounds: the front road-wheel angle [rad], its increment per step [rad], and the
    soft lateral-error bound e_max [m] the relaxation factor relaxes."""

    steer: float = np.radians(25.0)
    increment: float = np.radians(1.0)
    lateral_error: float = 1.0


def quadratic_program(psi, theta, gamma, xi, eta_ref, u_prev: float, w: MpcWeights, horizon: int,
                      control_horizon: int):
    """Eq 14 as 1/2 z' P z + q' z over z = [dU (Nc), w]: (P, q), and the prediction of the free
    response Psi xi + Gamma - eta_ref (for the constraints)."""
    nc = control_horizon
    qw = np.tile([w.heading, w.lateral], horizon)
    lower = np.tril(np.ones((nc, nc)))                                    # U = u_prev + L dU
    free = psi @ xi + gamma - eta_ref
    p = np.zeros((nc + 1, nc + 1))
    p[:nc, :nc] = 2.0 * (theta.T @ (qw[:, None] * theta) + w.increment * np.eye(nc) + w.steer * lower.T @ lower)
    p[nc, nc] = 2.0 * w.relaxation
    q = np.zeros(nc + 1)
    q[:nc] = 2.0 * (theta.T @ (qw * free) + w.steer * lower.T @ np.full(nc, u_prev))
    return p, q, free


def unconstrained_solution(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The minimum of 1/2 z' P z + q' z without bounds: z = -P^-1 q."""
    return -np.linalg.solve(p, q)


def constraints(theta, free, u_prev: float, bounds: MpcBounds, control_horizon: int):
    """Eq 15's bounds as l <= A z <= u (dense A): steer increments, steer, the relaxation
    factor w >= 0 and the softened lateral errors -e_max - w <= (eta - eta_ref)_Y <= e_max + w."""
    nc = control_horizon
    lat = theta[1::2]                                     # the Y rows of the prediction
    n_lat = lat.shape[0]
    a = np.zeros((2 * nc + 1 + 2 * n_lat, nc + 1))
    a[:nc, :nc] = np.eye(nc)                              # dU
    a[nc:2 * nc, :nc] = np.tril(np.ones((nc, nc)))        # U - u_prev
    a[2 * nc, nc] = 1.0                                   # w
    top = 2 * nc + 1
    a[top:top + n_lat, :nc], a[top:top + n_lat, nc] = lat, -1.0            # e_Y - w <= e_max
    a[top + n_lat:, :nc], a[top + n_lat:, nc] = lat, 1.0                   # e_Y + w >= -e_max
    e_free = free[1::2]
    lo, hi = np.empty(a.shape[0]), np.empty(a.shape[0])
    lo[:nc], hi[:nc] = -bounds.increment, bounds.increment
    lo[nc:2 * nc], hi[nc:2 * nc] = -bounds.steer - u_prev, bounds.steer - u_prev
    lo[2 * nc], hi[2 * nc] = 0.0, np.inf
    lo[top:top + n_lat], hi[top:top + n_lat] = -np.inf, bounds.lateral_error - e_free
    lo[top + n_lat:], hi[top + n_lat:] = -bounds.lateral_error - e_free, np.inf
    return a, lo, hi


class MpcQP:
    """The QP of one MPC step, set up once in OSQP (dense pattern: P upper triangle, A all
    entries) and updated and warm-started from the previous solution each step."""

    def __init__(self, control_horizon: int, horizon: int, eps: float = 1e-7, max_iter: int = 4000,
                 polishing: bool = True):
        nc = control_horizon
        self._n = nc + 1
        self._rows = 2 * nc + 1 + 2 * horizon
        self._osqp = osqp.OSQP()
        self._p_pattern = sparse.triu(np.ones((self._n, self._n)), format="csc")
        self._a_pattern = sparse.csc_matrix(np.ones((self._rows, self._n)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            self._osqp.setup(self._p_pattern, np.zeros(self._n), self._a_pattern, np.full(self._rows, -1.0),
                             np.full(self._rows, 1.0), eps_abs=eps, eps_rel=eps, max_iter=max_iter,
                             polishing=polishing, verbose=False, warm_starting=True)

    def solve(self, p: np.ndarray, q: np.ndarray, a: np.ndarray, lo: np.ndarray, hi: np.ndarray):
        """(z, status): z (Nc + 1,) or None when OSQP did not solve it."""
        px = _triu_csc_data(p)
        ax = a.T.ravel()                                   # column-major: the csc data of a dense A
        self._osqp.update(Px=px, Ax=ax, q=q, l=lo, u=hi)
        res = self._osqp.solve(raise_error=False)
        self.iterations = int(res.info.iter)               # of the latest solve, for the record
        ok = res.info.status_val in (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
        x = res.x if ok and res.x is not None and np.all(np.isfinite(res.x)) else None
        return x, res.info.status


def _triu_csc_data(p: np.ndarray) -> np.ndarray:
    """The csc data of the upper triangle of a dense square ``p``, column by column."""
    n = p.shape[0]
    return np.concatenate([p[: j + 1, j] for j in range(n)])


@dataclass(frozen=True)
class MpcStep:
    """One step's result: the steer to apply [rad], the increment [rad], the relaxation factor,
    whether the QP solved (else the last steer is held: the fallback), OSQP's status and its
    iterations."""

    steer: float
    increment: float
    relaxation: float
    solved: bool
    status: str
    iterations: int = 0


def mpc_step(x: np.ndarray, u_prev: float, eta_ref: np.ndarray, model: MpcModel, weights: MpcWeights,
             bounds: MpcBounds, horizon: int, control_horizon: int, period: float, qp: MpcQP) -> MpcStep:
    """Steps 1-5 of the module docstring at state ``x`` with the last steer ``u_prev`` [rad] and
    the stacked references ``eta_ref`` (2 Np,) = [psi_ref, Y_ref] per step; the first
    increment is applied (receding horizon). A QP that does not solve holds ``u_prev``."""
    a_hat, b_hat, c_hat, q_hat = augment(*discretise(*linearise(x, u_prev, model), period))
    psi, theta, gamma = prediction(a_hat, b_hat, c_hat, q_hat, horizon, control_horizon)
    p, q, free = quadratic_program(psi, theta, gamma, np.r_[x, u_prev], eta_ref, u_prev, weights, horizon,
                                   control_horizon)
    a, lo, hi = constraints(theta, free, u_prev, bounds, control_horizon)
    z, status = qp.solve(p, q, a, lo, hi)
    iterations = getattr(qp, "iterations", 0)
    if z is None:
        return MpcStep(u_prev, 0.0, 0.0, False, status, iterations)
    du = float(np.clip(z[0], -bounds.increment, bounds.increment))
    return MpcStep(float(np.clip(u_prev + du, -bounds.steer, bounds.steer)), du, float(z[-1]), True, status,
                   iterations)
