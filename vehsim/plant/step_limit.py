"""The largest physics step the plant's wheel-slip treatment is stable at: :func:`max_step`,
checked by :func:`check_step` where a scenario is built.

Why there is a limit.  The tyre's slip damping c = dFx/dvsx = Kx / Vx grows without bound
as the car slows (capped at Kx / (0.1 VXLOW) by the plant's slip denominator). The wheel's
spin sees it implicitly (the spin joint's damping, :func:`vehsim.plant.kernel.tyre_kernel`),
but the same force acts on the car at the contact point as an applied force, explicitly:
the chassis' share m_c of a wheel then has an explicit slip mode that is unstable where
dt c / m_c > 2, i.e. below

    V_u = dt Kx / (2 m_c).

Near standstill the car always passes through such a band; the question is only whether the
step-to-step oscillation it seeds stays small or grows into a limit cycle in which the wheel
bounces between both saturated sides of the force curve (past the peak the local slope is
<= 0 and the spin step itself is explicit). Measured (full-torque launches from rest of
evoque_ev, nissan_leaf, tesla_roadster, quarter_car_ref and seed000_ev at dt = 1, 2, 2.5, 3,
5 ms, seed000_ev also at 3.5, 4 ms and with half and twice its wheel inertia): all clean at
2 ms; at 2.5-3 ms the first wheels turn backwards (evoque_ev, quarter_car_ref); at 5 ms
seed000_ev's front wheels chatter (Fx flipping between +4.9 and -4.8 kN) up to 2.7 m/s and
its speed at 1 s is 22 % low. Kx / m_c is about 200-215 1/s per m/s for all of them, and the
clean runs are those where the unstable band stays within about twice the plant's slip floor,
V_u <= 0.2 VXLOW. So

    dt_max = 0.4 m_c VXLOW / Kx,

with m_c = Fz / g the static load of a corner and Kx its slip stiffness at that load, the
smaller over the two axles: 1.77-1.90 ms for the bundled vehicles (the default is 1 ms). The wheel inertia does not enter: halving or doubling it moved
the onset of chatter only between 3 and 4 ms (the spin is implicit; it decides how large the
limit cycle gets, not whether it starts).
"""

from __future__ import annotations

import math

import numpy as np

from vehsim.errors import ConfigError
from vehsim.tyre.magic_formula import MagicFormulaTyre, longitudinal_slip_stiffness
from vehsim.vehicle import GRAVITY, VehicleSpec

UNSTABLE_BAND = 0.2   # [-] V_u / VXLOW allowed (twice the plant's slip floor 0.1 VXLOW)


def max_step(vehicle: VehicleSpec, tyre: MagicFormulaTyre) -> float:
    """dt_max = 2 UNSTABLE_BAND m_c VXLOW / Kx [s] (module docstring), the smaller axle's."""
    m = vehicle.mass
    front = m.total * m.cg_to_rear_axle / vehicle.wheelbase / 2.0    # kg per front corner
    rear = m.total * m.cg_to_front_axle / vehicle.wheelbase / 2.0
    corner = np.array([front, rear])
    kx = longitudinal_slip_stiffness(tyre, corner * GRAVITY)
    return float(np.min(2.0 * UNSTABLE_BAND * corner * tyre.vxlow / kx))


def check_step(dt: float, vehicle: VehicleSpec, tyre: MagicFormulaTyre, source=None) -> None:
    """ConfigError on ``plant.dt`` when dt exceeds :func:`max_step`."""
    limit = max_step(vehicle, tyre)
    if dt > limit:
        raise ConfigError(source, "plant.dt", dt,
                          f"(0, {math.floor(limit * 1e5) / 1e5:g}] s for {vehicle.name} on {tyre.name} (0.4 m_c VXLOW / Kx: "
                          f"corner mass, the tyre's VXLOW and slip stiffness); a longer step "
                          f"makes the wheel slip chatter at low speed")
