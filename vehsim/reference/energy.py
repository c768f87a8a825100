"""Energy budget of a recorded run with motors and brakes off (the validation suite's check 6):
the mechanical energy of the recorded state against the work of the modelled dissipative terms.

    E = 1/2 m (vx^2 + vy^2 + vz^2) + 1/2 (Ix p^2 + Iy q^2 + Iz r^2) + 1/2 sum Iw omega^2
        + 1/2 sum m_u q'^2 + m g z + suspension springs + anti-roll bars + tyre vertical springs;

dissipation: drag k V^3, rolling resistance -My omega, tyre slip power
-(Fx (Vx - omega Rl) + Fy Vy) with the contact-point velocities Vx = omega Re / (1 + kappa),
Vy = |Vx| tan(alpha), the aligning moments' work -Mz (r + omega sin(gamma)) (the cambered
wheel's spin has the component omega sin(gamma) about the road normal: about 3 % of the
energy of the 40 deg steered coast goes there), the overturning moments' -Mx p, dampers
c q'^2 and the tyre's vertical damping. Approximations: Ix, Iy are the sprung mass's; the unsprung masses'
cross terms with the body rotation are left out (small for a 5 cm travel); Rl from the
static vertical law at the recorded Fz.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.integrate import cumulative_trapezoid as ctz

from vehsim.tyre.magic_formula import MagicFormulaTyre, vertical_force
from vehsim.vehicle import GRAVITY, WHEELS, VehicleSpec


def energy_budget(ch: Mapping[str, np.ndarray], veh: VehicleSpec, tyre: MagicFormulaTyre,
                  omit: tuple[str, ...] = ()) -> dict:
    """The energy lost by the recorded state ``ch`` (E0 - E [J]) and the integrated work of
    each dissipative term [J] over time; ``omit`` ("camber_spin") leaves a term out so a test
    can show the budget failing. Returns t, lost, dissipated, parts (term -> work) and the
    residual (lost - dissipated) / dissipated at the end."""
    t = ch["t"]
    dt = t[1] - t[0]
    mu_ = veh.unsprung_masses
    q = np.column_stack([ch[f"susp_travel_{w}"] for w in WHEELS])
    qd = np.gradient(q, dt, axis=0)
    om = np.column_stack([ch[f"omega_{w}"] for w in WHEELS])
    fz = np.column_stack([ch[f"fz_{w}"] for w in WHEELS])
    ke = (0.5 * veh.mass.total * (ch["vx"] ** 2 + ch["vy"] ** 2 + ch["vz"] ** 2)
          + 0.5 * (veh.mass.roll_inertia * ch["roll_rate"] ** 2 + veh.mass.pitch_inertia * ch["pitch_rate"] ** 2
                   + veh.mass.yaw_inertia * ch["yaw_rate"] ** 2)
          + 0.5 * veh.wheel.spin_inertia * (om ** 2).sum(axis=1) + 0.5 * (mu_ * qd ** 2).sum(axis=1))
    pe = veh.mass.total * GRAVITY * ch["z"]
    k = np.array([veh.suspension.front.wheel_rate] * 2 + [veh.suspension.rear.wheel_rate] * 2)
    c = np.array([veh.suspension.front.damping] * 2 + [veh.suspension.rear.damping] * 2)
    qref = -(veh.static_wheel_loads - mu_ * GRAVITY) / k
    springs = 0.5 * (k * (q - qref) ** 2).sum(axis=1)
    springs += 0.5 * veh.suspension.front.anti_roll * (q[:, 0] - q[:, 1]) ** 2
    springs += 0.5 * veh.suspension.rear.anti_roll * (q[:, 2] - q[:, 3]) ** 2
    # tyre vertical spring energy: integral of the static law up to the deflection carrying Fz
    rho_grid = np.linspace(0.0, 0.1, 4001)
    f_grid = np.array([vertical_force(tyre.p, r_, 0, 0, 0, 0, 0, 0) for r_ in rho_grid])
    e_grid = np.concatenate([[0.0], np.cumsum(0.5 * (f_grid[1:] + f_grid[:-1]) * np.diff(rho_grid))])
    rho = np.interp(fz, f_grid, rho_grid)
    tyre_pe = np.interp(rho, rho_grid, e_grid).sum(axis=1)
    energy = ke + pe + springs + tyre_pe

    rl = tyre.unloaded_radius * tyre.param("Q_RE0") - rho
    re = np.column_stack([ch[f"re_{w}"] for w in WHEELS])
    kap = np.column_stack([ch[f"kappa_{w}"] for w in WHEELS])
    alp = np.column_stack([ch[f"alpha_{w}"] for w in WHEELS])
    fx = np.column_stack([ch[f"fx_{w}"] for w in WHEELS])
    fy = np.column_stack([ch[f"fy_{w}"] for w in WHEELS])
    my = np.column_stack([ch[f"my_{w}"] for w in WHEELS])
    mz = np.column_stack([ch[f"mz_{w}"] for w in WHEELS])
    vxc = om * re / (1.0 + kap)
    vyc = np.abs(vxc) * np.tan(alp)
    gam = np.column_stack([ch[f"gamma_{w}"] for w in WHEELS])
    mx = np.column_stack([ch[f"mx_{w}"] for w in WHEELS])
    # Power of the tyre wrench on the wheel: F . v of the wheel material at the contact point
    # (Fx (Vx - omega Rl) + Fy Vy; Fz's part is the tyre spring and damper) + M . omega_wheel
    # with omega_wheel = carrier rate + omega a: Mz times n . omega_wheel = (yaw rate + steer
    # rate) + omega sin(gamma) (a cambered wheel's spin has a component about the road
    # normal), Mx times the roll rate, My times omega cos(gamma). The Mz steer-rate part is
    # returned by the steering servo holding the knuckle (its work on the car is -Mz steer
    # rate), so it is left out of both sides.
    p_slip = -(fx * (vxc - om * rl) + fy * vyc).sum(axis=1) - mz.sum(axis=1) * ch["yaw_rate"]
    if "camber_spin" not in omit:
        p_slip = p_slip - (mz * om * np.sin(gam)).sum(axis=1)
    p_slip = p_slip - mx.sum(axis=1) * ch["roll_rate"]
    p_rr = -(my * om * np.cos(gam)).sum(axis=1)
    v_h = np.hypot(ch["vx"], ch["vy"])
    p_drag = 0.5 * veh.aero.air_density * veh.aero.drag_area * v_h ** 3
    p_damp = (c * qd ** 2).sum(axis=1) + tyre.vertical_damping * (np.gradient(rho, dt, axis=0) ** 2).sum(axis=1)
    parts = {"drag": ctz(p_drag, t, initial=0), "rolling resistance": ctz(p_rr, t, initial=0),
             "tyre slip": ctz(p_slip, t, initial=0), "dampers": ctz(p_damp, t, initial=0)}
    dissipated = sum(parts.values())
    lost = energy[0] - energy
    return {"t": t, "lost": lost, "dissipated": dissipated, "parts": parts,
            "residual": float((lost[-1] - dissipated[-1]) / dissipated[-1])}
