"""Independent 1-D launch model: seed 002 eqs 3.12-3.13 (m v' = Fx - Da - Rr, J w' = T - r Fx)
in the rigid-wheel limit (no slip, no pitch motion).

    (m + sum J / (Re Rl)) v' = T / Rl - 0.5 rho CdA v^2 - QSY1 (R0 / Rl) m g

with T the driver's ramp, capped by the motor envelope (peak torque; power / w per driven
wheel, w = v / Re) and the driver's power limit. Rl is the driven wheels' loaded radius from
the tyre's vertical law at the load of eq 5 with quasi-static pitch transfer (m a h / l), Re
the effective rolling radius, both from the tyre model (vehsim.tyre, the one piece shared with
the plant).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from vehsim.tyre.magic_formula import MagicFormulaTyre, effective_rolling_radius, static_deflection
from vehsim.vehicle import GRAVITY, VehicleSpec

MPH = 0.44704  # m/s


def rigid_wheel_launch(vehicle: VehicleSpec, tyre: MagicFormulaTyre, options: dict,
                       wheel_power: float | None = None, target: float = 60.0 * MPH,
                       dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """The launch from rest of ``vehicle`` on ``tyre``, integrated by solve_ivp (max step
    ``dt`` [s]) until the speed reaches ``target`` [m/s]. ``options``: the launch driver's
    (``torque`` [N m], ``ramp_time`` [s], ``power_slope``, ``power_offset`` [W]);
    ``wheel_power`` [W, all driven wheels] replaces the motors' rated power.
    Returns (t [s], v [m/s])."""
    m, h, l = vehicle.mass.total, vehicle.mass.cg_height, vehicle.wheelbase
    driven = vehicle.motor.wheel_mask.astype(bool)
    n = int(driven.sum())
    rear = bool(driven[2])
    static = float(vehicle.static_wheel_loads[driven][0])
    t_max = n * vehicle.motor.max_torque
    p_motor = (vehicle.motor.max_power * n) if wheel_power is None else wheel_power
    ramp, torque = float(options.get("ramp_time", 1.0)), float(options["torque"])
    slope, offset = float(options.get("power_slope", 0.0)), float(options.get("power_offset", math.inf))
    r0, krr = tyre.param("UNLOADED_RADIUS"), tyre.param("QSY1")
    k_drag = 0.5 * vehicle.aero.air_density * vehicle.aero.drag_area
    inertia = 4 * vehicle.wheel.spin_inertia

    def radii(a):
        fz = static + (1 if rear else -1) * m * a * h / (l * n)
        return r0 - static_deflection(tyre, fz), effective_rolling_radius(tyre.p, fz, 10.0, 0.0)

    def accel(t, v):
        a = 0.0
        for _ in range(3):  # Rl depends weakly on a through the load transfer: fixed point
            rl, re = radii(a)
            tq = min(torque * min(t / ramp, 1.0), t_max)
            if v > 0.0:
                w = v / re
                tq = min(tq, p_motor / w, (slope * v + offset) / w)
            a = (tq / rl - k_drag * v * v - krr * (r0 / rl) * m * GRAVITY) / (m + inertia / (re * rl))
        return a

    def rhs(t, y):
        return [accel(t, max(y[0], 0.0))]

    reach = lambda t, y: y[0] - target  # noqa: E731
    reach.terminal = True
    sol = solve_ivp(rhs, (0.0, 120.0), [0.0], max_step=dt, events=reach, rtol=1e-8, atol=1e-9)
    return sol.t, sol.y[0]
