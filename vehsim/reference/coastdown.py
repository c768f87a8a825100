"""Free rolling on the level: the deceleration of drag and rolling resistance over the
effective mass (the coast-down reference of the validation suite, check 5).

    m_eff dv/dt = -(0.5 rho CdA v^2 + sum |My| / Rl),   m_eff = m + sum Iw / (Rl Re)

with My the tyre's rolling-resistance moment and Re its effective rolling radius at the static
wheel loads, Rl the loaded radius of the tyre's vertical law there.
"""

from __future__ import annotations

import numpy as np

from vehsim.tyre.magic_formula import MagicFormulaTyre, effective_rolling_radius, static_deflection
from vehsim.vehicle import VehicleSpec


def free_rolling_deceleration(vehicle: VehicleSpec, tyre: MagicFormulaTyre, v: float) -> float:
    """dv/dt [m/s^2] of free rolling at speed v [m/s] (negative)."""
    loads = vehicle.static_wheel_loads
    rl = np.array([tyre.unloaded_radius * tyre.param("Q_RE0") - static_deflection(tyre, fz) for fz in loads])
    re = np.array([effective_rolling_radius(tyre.p, fz, v / tyre.unloaded_radius, 0.0) for fz in loads])
    my = tyre.evaluate(loads, 0.0, 0.0, 0.0, 0.0, v, use_mode=111)["My"]
    drag = 0.5 * vehicle.aero.air_density * vehicle.aero.drag_area * v * v
    m_eff = vehicle.mass.total + np.sum(vehicle.wheel.spin_inertia / (rl * re))
    return float(-(drag + np.sum(np.abs(my) / rl)) / m_eff)
