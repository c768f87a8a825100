"""What a perfect slip controller could get out of the road: the plant tyre's longitudinal peak,
the friction-limited launch and the ideal stopping distance. The bounds issue 15's targets are
measured against (plant side: it reads the plant's tyre and the road's friction).

* :func:`longitudinal_peak`: the slip kappa* and force of the Magic Formula's pure-longitudinal
  peak at load Fz and road friction mu (the plant scales the tyre's friction by mu / mu_test,
  LMUX), driving or braking. The Magic Formula's peak slip moves with mu (B = K / (C D), D
  proportional to mu, K not): the "optimum slip" is a function of the surface.
* :func:`friction_limited_launch`: every driven wheel at its peak force from rest, with the
  quasi-static pitch transfer m a h / l, the motors' envelope (peak torque, power / omega), the
  wheels' spin inertia, aerodynamic drag and rolling resistance (QSY1); integrated until the
  target speed. A controller at the friction limit cannot beat it.
* :func:`ideal_stopping_distance`: v0^2 / (2 mu_peak g), with mu_peak the tyre's peak
  longitudinal friction (force / load) at the static loads (:func:`braking_peak_friction`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from vehsim.tyre.magic_formula import MagicFormulaTyre
from vehsim.vehicle import GRAVITY, VehicleSpec

PEAK_SPEED = 10.0  # m/s: the speed the peak is evaluated at (the pure-slip MF has no speed term but rolling resistance)


@dataclass(frozen=True)
class Peak:
    """The longitudinal peak at one load: slip kappa* [-] (signed), force Fx* [N] (signed),
    and the friction Fx* / Fz [-] (>= 0)."""

    slip: float
    force: float
    friction: float


def longitudinal_peak(tyre: MagicFormulaTyre, fz: float, mu: float, braking: bool = False,
                      mu_test: float = 1.0) -> Peak:
    """The pure-longitudinal peak of ``tyre`` at load ``fz`` [N] on road friction ``mu`` [-]
    (module notes), for driving (kappa > 0) or braking (kappa < 0); ``mu_test`` the friction
    of the tyre's test surface (the vehicle's ``wheel.mu_test``)."""
    scale = mu / mu_test
    sign = -1.0 if braking else 1.0

    def fx(kappa):
        return float(tyre.evaluate(fz, sign * kappa, 0.0, 0.0, 0.0, PEAK_SPEED, P=tyre.nompres,
                                   mu_scale_x=scale)["Fx"].ravel()[0])

    grid = np.linspace(0.002, 0.6, 300)
    values = sign * tyre.evaluate(fz, sign * grid, 0.0, 0.0, 0.0, PEAK_SPEED, P=tyre.nompres,
                                  mu_scale_x=scale)["Fx"]
    k = int(np.argmax(values))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    best = minimize_scalar(lambda x: -sign * fx(x), bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-6})
    force = fx(float(best.x))
    return Peak(sign * float(best.x), force, abs(force) / fz)


def braking_peak_friction(vehicle: VehicleSpec, tyre: MagicFormulaTyre, mu: float) -> float:
    """mu_peak [-]: the four tyres' peak braking force over their static load (sum Fx* / sum Fz)."""
    loads = vehicle.static_wheel_loads
    mu_test = vehicle.wheel.mu_test
    return sum(abs(longitudinal_peak(tyre, float(fz), mu, True, mu_test).force) for fz in loads) / float(loads.sum())


def ideal_stopping_distance(speed: float, mu_peak: float) -> float:
    """v0^2 / (2 mu_peak g) [m] from ``speed`` [m/s]."""
    return speed * speed / (2.0 * mu_peak * GRAVITY)


@dataclass(frozen=True)
class LaunchBound:
    """The friction-limited launch to ``target`` [m/s]: time [s], distance [m], and the mean
    acceleration [m/s^2]."""

    target: float
    time: float
    distance: float

    @property
    def mean_acceleration(self) -> float:
        return self.target / self.time


def friction_limited_launch(vehicle: VehicleSpec, tyre: MagicFormulaTyre, mu: float,
                            target: float = 50.0 / 3.6) -> LaunchBound:
    """The launch from rest with every driven wheel at its longitudinal peak (module notes)."""
    m, h, l = vehicle.mass.total, vehicle.mass.cg_height, vehicle.wheelbase
    driven = vehicle.motor.wheel_mask.astype(bool)
    static = vehicle.static_wheel_loads
    axle_sign = np.array([-1.0, -1.0, 1.0, 1.0])          # the front unloads when accelerating
    radius = vehicle.wheel.rolling_radius
    t_max, p_max = vehicle.motor.max_torque * vehicle.motor.gear_ratio, vehicle.motor.max_power
    krr, k_drag = tyre.param("QSY1"), 0.5 * vehicle.aero.air_density * vehicle.aero.drag_area
    inertia = 4.0 * vehicle.wheel.spin_inertia
    peak_at = _peak_table(tyre, mu, vehicle.wheel.mu_test, float(static.min()) * 0.5, float(static.max()) * 1.5)

    def accel(v: float) -> float:
        a = 0.0
        for _ in range(4):   # the loads depend on a through the pitch transfer: fixed point
            fz = static + axle_sign * m * a * h / (2.0 * l)
            w = max(v / radius, 1e-6)
            wheel_force = np.minimum(peak_at(fz[driven]), min(t_max, p_max / w) / radius)
            a = (wheel_force.sum() - k_drag * v * v - krr * m * GRAVITY) / (m + inertia / radius**2)
        return max(a, 0.0)

    reach = lambda t, y: y[0] - target  # noqa: E731
    reach.terminal = True
    sol = solve_ivp(lambda t, y: [accel(max(y[0], 0.0)), y[0]], (0.0, 600.0), [0.0, 0.0],
                    max_step=0.05, events=reach, rtol=1e-8, atol=1e-9)
    if not sol.t_events[0].size:
        raise ValueError(f"{vehicle.name} does not reach {target} m/s on mu {mu} within 600 s")
    return LaunchBound(target, float(sol.t_events[0][0]), float(sol.y_events[0][0][1]))


def _peak_table(tyre: MagicFormulaTyre, mu: float, mu_test: float, fz_lo: float, fz_hi: float):
    """Fx*(Fz) [N] by linear interpolation over 12 loads in [fz_lo, fz_hi] (the peak is smooth in Fz)."""
    loads = np.linspace(fz_lo, fz_hi, 12)
    forces = np.array([longitudinal_peak(tyre, float(fz), mu, False, mu_test).force for fz in loads])
    return lambda fz: np.interp(fz, loads, forces)


def optimum_slips(vehicle: VehicleSpec, tyre: MagicFormulaTyre, mu: float) -> dict[str, float]:
    """The tyre's peak slip at the static front and rear loads on ``mu``, driving and braking."""
    front, rear = float(vehicle.static_wheel_loads[0]), float(vehicle.static_wheel_loads[2])
    return {f"{axle}_{mode}": longitudinal_peak(tyre, fz, mu, mode == "brake", vehicle.wheel.mu_test).slip
            for axle, fz in (("front", front), ("rear", rear)) for mode in ("drive", "brake")}
