"""Seed 004's estimation model, and a richer planar one in its place, as pure functions of
(state, input, parameters).

State x (seed 004 eq 1, the two cornering stiffnesses appended as random-walk parameters):
    [r, psi, beta, x_cog, y_cog, c_front, c_rear]
    yaw rate [rad/s], yaw [rad], sideslip at the CG [rad], CG position in the world [m], axle
    cornering stiffnesses [N/rad] (positive, two tyres each)
Input u = [delta, v, ax, ay, delta_r, mz_x, mu]: front road-wheel angle [rad], absolute
speed [m/s], measured longitudinal and lateral acceleration [m/s^2] (the planar model's load
transfer only), rear road-wheel angle [rad] (0 without 4WS), the yaw moment of the
longitudinal tyre forces [N m] (torque vectoring: -sum y_i Fx_i, taken from the wheel torques;
0 for the seed's car, whose rear motors get equal torques) and the road friction [-] (the planar model's tyres only). A yaw
controller's rear steer and torque vectoring would otherwise be read as sideslip.

Both models share the body dynamics (small angles, vx ~ v, vy = v beta, as the seed says):

    m v (dbeta/dt + r) = Fy,   Iz dr/dt = Mz + mz_x,   dpsi/dt = r,
    dx/dt = v cos(psi + beta),   dy/dt = v sin(psi + beta),   dc/dt = 0 (zero-order hold)

and the measurement model h(x, u) = [four wheel speeds [m/s], r, Fy / m]: each wheel centre's
speed along its heading from vx, vy, steer and yaw rate (the seed's alteration ii), the yaw
rate and the lateral acceleration the IMU also measures ("which also serve as measurement
data", seed 004 IV-A). They differ in how Fy and Mz come from the slip angles:

* ``single_track`` (seed 004 III): one slip angle per axle from vx, vy, steer and yaw rate
  (alteration i), alpha_f = delta - (vy + lf r)/vx, alpha_r = delta_r - (vy - lr r)/vx, linear tyres
  Fy_axle = c alpha, Fy = Fy_f + Fy_r, Mz = lf Fy_f - lr Fy_r.
* ``planar`` (seed 000 eqs 1-5): a slip angle per wheel on the track, quasi-static loads
  from the measured ax, ay (eq 5), the ECU's Magic Formula at those loads with the slip
  angle scaled by c_axle / c_axle,nominal (the similarity method: the initial slope is the
  estimated stiffness, the peak stays mu Fz), forces summed by eqs 1-3.

The filter sees only :class:`EstimationModel`: swapping the model does not touch it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from controllers.common.magic_formula import MagicFormula, wheel_sides
from controllers.common.planar import PlanarParams, body_forces, wheel_loads
from controllers.common.wheel import wheel_ground_speed, wheel_lateral_speed
from vehsim.ecu_api import Calibration

R, PSI, BETA, X, Y, CF, CR = range(7)   # state slots
N_STATE = 7
DELTA, SPEED, AX, AY, DELTA_R, MZ_X, MU = range(7)   # input slots
N_INPUT = 7
N_MEASUREMENT = 6                        # four wheel speeds, yaw rate, lateral acceleration
# Typical magnitudes of the state: the finite-difference steps scale with them.
STATE_SCALE = np.array([0.1, 0.1, 0.01, 1.0, 1.0, 1e4, 1e4])
MIN_SPEED = 1.0   # m/s: the slip angles' denominator never below this


@dataclass(frozen=True)
class SingleTrackParams:
    """m [kg], iz [kg m^2], lf, lr [m], track_front, track_rear [m], the front and rear
    pneumatic trails t_f, t_r [m] (0: the seed's model without aligning moment)."""

    m: float
    iz: float
    lf: float
    lr: float
    track_front: float
    track_rear: float
    trail_front: float = 0.0
    trail_rear: float = 0.0

    @classmethod
    def from_calibration(cls, cal: Calibration, aligning: bool = False) -> SingleTrackParams:
        """``aligning``: with the ECU tyre's pneumatic trails at the static loads."""
        v = cal.vehicle
        trails = (cal.tyre.pneumatic_trail[0], cal.tyre.pneumatic_trail[2]) if aligning else (0.0, 0.0)
        return cls(v.mass.total, v.mass.yaw_inertia, v.mass.cg_to_front_axle, v.mass.cg_to_rear_axle,
                   v.track.front, v.track.rear, float(trails[0]), float(trails[1]))

    @property
    def wheel_xy(self) -> np.ndarray:
        bf, br = self.track_front / 2, self.track_rear / 2
        return np.array([[self.lf, bf], [self.lf, -bf], [-self.lr, br], [-self.lr, -br]])


@dataclass(frozen=True, eq=False)
class PlanarTrackParams:
    """The planar model: the vehicle (:class:`PlanarParams`), the ECU's tyre, the axle
    stiffnesses the tyre has at the static loads [N/rad] (2,) and each wheel's side of the tyre
    file (4,). The tyre's coefficients at the last loads are kept (:meth:`at_loads`): the
    loads depend on the input alone, and a filter update evaluates the model at one input
    for many states."""

    planar: PlanarParams
    tyre: MagicFormula
    nominal_stiffness: np.ndarray
    side: np.ndarray

    @classmethod
    def from_calibration(cls, cal: Calibration) -> PlanarTrackParams:
        c = np.asarray(cal.tyre.cornering_stiffness, float)
        tyre = MagicFormula.from_params(cal.tyre.params, cal.vehicle.wheel.mu_test)
        return cls(PlanarParams.from_calibration(cal), tyre, np.array([c[0] + c[1], c[2] + c[3]]),
                   wheel_sides(cal.tyre.side))

    def at_loads(self, ax: float, ay: float):
        """The tyre at the eq 5 loads of (ax, ay) [m/s^2] (a LoadPoint), from the last call's
        when the accelerations are the same."""
        last = self.__dict__.get("_last_loads")
        if last is None or last[0] != ax or last[1] != ay:
            last = (ax, ay, self.tyre.at_load(wheel_loads(ax, ay, self.planar)))
            self.__dict__["_last_loads"] = last
        return last[2]

    @property
    def m(self) -> float:
        return self.planar.m

    @property
    def iz(self) -> float:
        return self.planar.iz

    @property
    def wheel_xy(self) -> np.ndarray:
        return self.planar.wheel_xy


def _steer(u) -> np.ndarray:
    """(4,) road-wheel angles: the input's front angle at the front wheels, its rear at the rear."""
    return np.array([u[DELTA], u[DELTA], u[DELTA_R], u[DELTA_R]], dtype=float)


# Every function below takes states x (..., 7): a batch of states (the finite-difference
# perturbations of a Jacobian) evaluates in one call.

def single_track_forces(x: np.ndarray, u: np.ndarray, p: SingleTrackParams):
    """(Fy_front, Fy_rear, Fy, Mz) [N, N, N, N m], each (...): stiffness times slip angle per
    axle; the aligning moments -t Fy shorten the front's arm and lengthen the rear's
    (controllers.common.bicycle)."""
    vx = max(u[SPEED], MIN_SPEED)
    vy = u[SPEED] * x[..., BETA]
    fyf = x[..., CF] * (u[DELTA] - (vy + p.lf * x[..., R]) / vx)
    fyr = x[..., CR] * (u[DELTA_R] - (vy - p.lr * x[..., R]) / vx)
    return fyf, fyr, fyf + fyr, (p.lf - p.trail_front) * fyf - (p.lr + p.trail_rear) * fyr


def planar_forces(x: np.ndarray, u: np.ndarray, p: PlanarTrackParams):
    """(Fy_front, Fy_rear, Fy, Mz): per-wheel slip angles and Magic Formula forces at the
    quasi-static loads, the stiffnesses as slip scale factors (module docstring)."""
    v = u[SPEED]
    vx, vy, r = max(v, MIN_SPEED), v * x[..., BETA, None], x[..., R, None]      # (..., 1): per state
    steer = _steer(u)
    along = wheel_ground_speed(vx, vy, r, steer, p.wheel_xy)
    across = wheel_lateral_speed(vx, vy, r, steer, p.wheel_xy)
    # The angle of the wheel heading past its velocity (+ gives +Fy, as the single track's);
    # the ISO-W slip angle the Magic Formula takes is its negative.
    alpha = -np.arctan2(across, along)
    scale = np.repeat(np.stack([x[..., CF], x[..., CR]], axis=-1) / p.nominal_stiffness, 2, axis=-1)
    fy = p.at_loads(float(u[AX]), float(u[AY])).lateral(-alpha * scale, u[MU], p.side)
    forces = body_forces(np.zeros_like(fy), fy, steer, p.planar)
    return fy[..., 0] + fy[..., 1], fy[..., 2] + fy[..., 3], forces[..., 1], forces[..., 2]


@dataclass(frozen=True, eq=False)
class EstimationModel:
    """A model the filter can run: its parameters and the function giving (Fy_front, Fy_rear,
    Fy, Mz) from (x, u, params)."""

    name: str
    params: Any
    forces: Callable[[np.ndarray, np.ndarray, Any], tuple[float, float, float, float]]

    @classmethod
    def from_calibration(cls, name: str, cal: Calibration, aligning: bool = False) -> EstimationModel:
        """Model ``name`` (a key of :data:`MODELS`) on the ECU's calibration; ``aligning``: the
        single track with the tyres' aligning moments (the planar model has none)."""
        build, forces = MODELS[name]
        return cls(name, build(cal, aligning), forces)


# name: (parameters from (calibration, aligning), force function)
MODELS = {"single_track": (SingleTrackParams.from_calibration, single_track_forces),
          "planar": (lambda cal, aligning: PlanarTrackParams.from_calibration(cal), planar_forces)}
MODEL_NAMES = tuple(MODELS)


def derivatives(x: np.ndarray, u: np.ndarray, model: EstimationModel) -> np.ndarray:
    """dx/dt (..., 7) (module docstring)."""
    p = model.params
    _, _, fy, mz = model.forces(x, u, p)
    v = u[SPEED]
    r, heading = x[..., R], x[..., PSI] + x[..., BETA]
    zero = np.zeros_like(r)
    return np.stack([(mz + u[MZ_X]) / p.iz, r, fy / (p.m * max(v, MIN_SPEED)) - r, v * np.cos(heading), v * np.sin(heading),
                     zero, zero], axis=-1)


def transition(x: np.ndarray, u: np.ndarray, model: EstimationModel, dt: float) -> np.ndarray:
    """x(k+1) (..., 7) over ``dt`` [s] by the midpoint rule (second order; the yaw mode of a car
    is about 1-2 Hz, dt 10 ms)."""
    half = x + 0.5 * dt * derivatives(x, u, model)
    return x + dt * derivatives(half, u, model)


def measurement(x: np.ndarray, u: np.ndarray, model: EstimationModel) -> np.ndarray:
    """h(x, u) (..., 6): wheel-centre speeds along their headings [m/s] (4), yaw rate [rad/s],
    lateral acceleration Fy / m [m/s^2]."""
    p = model.params
    v, r = u[SPEED], x[..., R, None]
    speeds = wheel_ground_speed(v, v * x[..., BETA, None], r, _steer(u), p.wheel_xy)
    _, _, fy, _ = model.forces(x, u, p)
    return np.concatenate([speeds, r, (fy / p.m)[..., None]], axis=-1)
