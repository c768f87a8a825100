"""The plant-side linear references: the bicycle model of a vehicle on its tyre (the model
itself, :class:`controllers.common.bicycle.BicycleModel`, is defined once on the ECU side) and
the quasi-static two-track car.

States [vy, r] (lateral velocity [m/s], yaw rate [rad/s]), input front road-wheel angle delta
[rad]; axle cornering stiffnesses C_f, C_r [N/rad] (two tyres each, at the static loads) and,
optionally, the tyres' pneumatic trails t_f, t_r [m] (aligning moment Mz = -t Fy):

    m (dvy/dt + vx r) = Fyf + Fyr,    Iz dr/dt = (lf - t_f) Fyf - (lr + t_r) Fyr,
    Fyf = C_f (delta - (vy + lf r)/vx),   Fyr = -C_r (vy - lr r)/vx.

Steady state: r/delta = vx / (L + K vx^2) with the understeer gradient
K = (m / L') ((lr + t_r) / C_f - (lf - t_f) / C_r) [rad s^2/m], L' = L - t_f + t_r; with zero
trails this is the textbook K = (m / L) (lr / C_f - lf / C_r). Characteristic speed
sqrt(L / K) for K > 0. The trails' aligning moments add understeer (Gillespie,
Fundamentals of Vehicle Dynamics, ch. 6; Pacejka, Tire and Vehicle Dynamics, sec. 1.3).

The bicycle model is the car at its static loads with no drive force. For a front-heavy car
its K is a small difference of large terms (seed000_ev: (lr + t_r)/C_f is 4.2 times K), so
small changes of the axle characteristics move K a lot: a 1 % stiffer rear axle is +3 % of
K. ``steady_cornering`` is the quasi-static two-track car at an operating point (speed,
ax, ay) with what the bicycle model leaves out: load transfer onto load-sensitive tyres,
drive slip, the tyres' zero-slip forces and moments under unequal loads, the yaw moment of
unequal left/right Fx. ``quasi_static_understeer_gradient`` is its ISO 4138 gradient. For
seed000_ev at 80 km/h it gives K = 0.95 deg/g against the bicycle model's 0.87 deg/g
(+4.5 % from the longitudinal load transfer of the tractive force, +3 % from the lateral
transfer (about 2/3 of it first order in ay: the tyres' Fz-dependent ply-steer / conicity
forces and residual torque stop cancelling left/right), +2.4 % from rolling-resistance Fx
differences at equal motor torques, -1.2 % from the drive slip, -0.3 % tyre curvature);
the 14-DOF plant (camber off) agrees with it within 1 % (tests/test_validate_cornering.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.bicycle import BicycleModel
from vehsim.tyre.magic_formula import (MagicFormulaTyre, cornering_stiffness, static_deflection,
                                       vertical_force)
from vehsim.vehicle import GRAVITY, VehicleSpec


def bicycle_model(vehicle: VehicleSpec, tyre: MagicFormulaTyre, aligning: bool = False) -> BicycleModel:
    """The bicycle model of ``vehicle`` on ``tyre``: axle stiffnesses at the static loads (the
    plant's Magic Formula); ``aligning`` adds the tyres' pneumatic trails."""
    loads = vehicle.static_wheel_loads
    c = np.asarray(cornering_stiffness(tyre, loads), dtype=float)
    trails = pneumatic_trail(tyre, loads[[0, 2]]) if aligning else (0.0, 0.0)
    return BicycleModel.from_axles(vehicle, c, trails)


def pneumatic_trail(tyre: MagicFormulaTyre, fz) -> np.ndarray:
    """Pneumatic trail -dMz/dFy at zero slip [m], by central differences in alpha."""
    fz = np.asarray(fz, dtype=float)
    h = 1e-4
    plus = tyre.evaluate(fz, 0.0, h, 0.0, 0.0, tyre.longvl, use_mode=111)
    minus = tyre.evaluate(fz, 0.0, -h, 0.0, 0.0, tyre.longvl, use_mode=111)
    return -(plus["Mz"] - minus["Mz"]) / (plus["Fy"] - minus["Fy"])


def _two_track_gradient(vehicle: VehicleSpec, tyre: MagicFormulaTyre, speed: float) -> float | None:
    """Quasi-static two-track understeer gradient [deg/g] at ``speed`` [m/s] over 0.5-2 m/s^2;
    None (JSON null) where the steady state has no solution (e.g. an unstable car)."""
    try:
        return math.degrees(quasi_static_understeer_gradient(vehicle, tyre, speed=speed)) * GRAVITY
    except (ValueError, RuntimeError, FloatingPointError):
        return None


# A characteristic or critical speed above this is no speed a car reaches: the car is neutral.
NEUTRAL_SPEED_KPH = 500.0


def handling_character(understeer_gradient: float, wheelbase: float) -> tuple[str, float | None]:
    """("understeer" | "oversteer" | "neutral", the characteristic or critical speed [km/h],
    None when neutral) of a car with understeer gradient K [rad/(m/s^2)]: sqrt(L/|K|) is the
    speed of maximum yaw gain of an understeering car and the speed at which an oversteering
    one becomes unstable; above NEUTRAL_SPEED_KPH the car is neutral for any speed it drives."""
    k = understeer_gradient
    if k == 0.0 or math.sqrt(wheelbase / abs(k)) * 3.6 > NEUTRAL_SPEED_KPH:
        return "neutral", None
    return ("understeer" if k > 0 else "oversteer"), math.sqrt(wheelbase / abs(k)) * 3.6


def vehicle_info(vehicle: VehicleSpec, tyre: MagicFormulaTyre) -> dict:
    """What ``vehsim info`` prints: masses, loads, stiffnesses, understeer, speeds."""
    bike = bicycle_model(vehicle, tyre, aligning=True)
    loads = vehicle.static_wheel_loads

    c = np.asarray(cornering_stiffness(tyre, loads), dtype=float)
    character, v_char = handling_character(bike.understeer_gradient, bike.wheelbase)
    handling = {"understeer": f"understeer, characteristic speed {v_char:.0f} km/h" if v_char else "",
                "oversteer": f"oversteer, critical speed {v_char:.0f} km/h" if v_char else "",
                "neutral": f"neutral (characteristic speed above {NEUTRAL_SPEED_KPH:.0f} km/h)"}[character]
    return {
        "name": vehicle.name,
        "description": vehicle.description,
        "mass_kg": vehicle.mass.total,
        "sprung_mass_kg": vehicle.mass.sprung,
        "wheelbase_m": vehicle.wheelbase,
        "static_wheel_loads_N": dict(zip(("fl", "fr", "rl", "rr"), loads.round(1).tolist())),
        "front_axle_load_share": float((loads[0] + loads[1]) / (vehicle.mass.total * GRAVITY)),
        "tyre": tyre.name,
        "cornering_stiffness_per_tyre_N_per_rad": dict(zip(("fl", "fr", "rl", "rr"), c.round(0).tolist())),
        "pneumatic_trail_front_rear_m": [round(bike.trail_front, 4), round(bike.trail_rear, 4)],
        "understeer_gradient_deg_per_g": math.degrees(bike.understeer_gradient) * GRAVITY,
        "understeer_gradient_rad_s2_per_m": bike.understeer_gradient,
        # the same car with load transfer, drive slip and zero-slip tyre forces (two-track)
        "understeer_gradient_80kph_two_track_deg_per_g": _two_track_gradient(vehicle, tyre, 80.0 / 3.6),
        "handling": handling,
        "characteristic_speed_kph": v_char if character == "understeer" else None,
        "critical_speed_kph": v_char if character == "oversteer" else None,
        "four_wheel_steering": vehicle.steering.rear_steer,
        "driven_wheels": list(vehicle.motor.driven),
    }


# ---- quasi-static two-track reference ----------------------------------------------------------
@dataclass(frozen=True)
class SteadyCornering:
    """A quasi-static cornering state of :func:`steady_cornering` (SI, ISO signs, wheel order
    fl fr rl rr; ``delta`` the front road-wheel angle, ``understeer_angle`` =
    delta - atan(L r / vx), the steer beyond the Ackermann angle of the path)."""
    speed: float
    ay: float
    ax: float
    delta: float
    yaw_rate: float
    vy: float
    torque: float          # per driven wheel [N m]
    fz: np.ndarray
    fx: np.ndarray
    fy: np.ndarray
    mz: np.ndarray
    kappa: np.ndarray
    alpha: np.ndarray
    wheelbase: float

    @property
    def understeer_angle(self) -> float:
        return self.delta - math.atan(self.wheelbase * self.yaw_rate / self.speed)


def roll_stiffness(vehicle: VehicleSpec, tyre: MagicFormulaTyre,
                   suspension_scale: float = 1.0) -> tuple[float, float]:
    """Front and rear roll stiffness [N m/rad] of the compliant car: springs and anti-roll
    bars (times ``suspension_scale``, 1000 for the plant's ``stiff_suspension``) in series
    with the tyres' vertical stiffness at the static loads."""
    loads = vehicle.static_wheel_loads
    out = []
    for i, (axle, b) in enumerate(((vehicle.suspension.front, vehicle.track.front),
                                   (vehicle.suspension.rear, vehicle.track.rear))):
        rho, h = static_deflection(tyre, loads[2 * i]), 1e-5
        kt = (vertical_force(tyre.p, rho + h, 0, 0, 0, 0, 0, 0)
              - vertical_force(tyre.p, rho - h, 0, 0, 0, 0, 0, 0)) / (2 * h)
        k_susp = (0.5 * axle.wheel_rate + axle.anti_roll) * suspension_scale * b * b
        out.append(1.0 / (1.0 / k_susp + 1.0 / (0.5 * kt * b * b)))
    return out[0], out[1]


def steady_cornering(vehicle: VehicleSpec, tyre: MagicFormulaTyre, speed: float, ay: float, *,
                     ax: float = 0.0, yaw_acceleration: float = 0.0, mu: float = 1.0,
                     share_front: float | None = None, use_mode: int = 111) -> SteadyCornering:
    """Quasi-static cornering of the two-track car at ``speed`` [m/s] with lateral
    acceleration ``ay`` = vx r [m/s^2] and forward acceleration ``ax`` [m/s^2]: the steady
    solution (dvy/dt = 0, d(omega)/dt = ax / Re, dr/dt = ``yaw_acceleration``, 0 unless the
    radius is held while the speed changes: ax / R) of

        m (ax - vy r) = sum Fx_body - Dx,   m ay = sum Fy_body - Dy,
        Iz dr/dt = sum (x_i Fy_body_i - y_i Fx_body_i) + sum Mz_i,
        Iw d(omega_i)/dt = w_i T - Rl_i Fx_i + My_i       (equal torque T per driven wheel),

    parallel front steer delta, the Magic Formula (combined slip, mirrored wheels as in the
    plant, zero camber, no turn slip) at the quasi-static loads

        rear - front transfer:  (m (ax - vy r) h + D (h + h_aero) - sum My) / l,
        rear - front also:      + Iw sum(omega') (the wheels' spin momentum, omega' = ax / R)
        left - right transfer:  (m ay h + Iw sum(omega) r + sum Mx) / (1 - m g h / k_roll),
                                split front/rear by the roll-stiffness share
                                (``roll_stiffness``), over each track; Iw sum(omega) r is the
                                wheels' gyroscopic moment, the factor the weight's moment
                                through the roll on tyres and springs (roll axis at the
                                ground; the slide-joint wheels roll with the body, so all of
                                the mass at the total CG height; k_roll = k_front + k_rear).

    This is the linear bicycle model's physics plus what it leaves out and the plant has:
    load transfer with load-sensitive tyres (longitudinal from the tractive force, lateral
    from cornering), the tyres' zero-slip force and moment (ply-steer and conicity terms,
    residual torque) that no longer cancel between left and right under load transfer,
    the drive slip of each tyre (combined slip), and the yaw moment of unequal left/right
    Fx (equal torques, unequal rolling resistance). No camber, no suspension kinematics,
    no transients (the plant runs with ``plant.tyre_camber = false`` to be compared).
    """
    v = vehicle
    m, iz, h = v.mass.total, v.mass.yaw_inertia, v.mass.cg_height
    lf, lr = v.mass.cg_to_front_axle, v.mass.cg_to_rear_axle
    l = lf + lr
    bf, br = v.track.front, v.track.rear
    xs = np.array([lf, lf, -lr, -lr])
    ys = np.array([bf, -bf, br, -br]) / 2
    steered = np.array([1.0, 1.0, 0.0, 0.0])
    side = np.array([1.0, -1.0, 1.0, -1.0]) * (1.0 if tyre.side == "LEFT" else -1.0)
    driven = np.array([1.0 if w in v.motor.driven else 0.0 for w in ("fl", "fr", "rl", "rr")])
    k_front, k_rear = roll_stiffness(v, tyre)
    share = k_front / (k_front + k_rear) if share_front is None else share_front
    # the car's weight through its roll on the tyres and springs (the slide-joint wheels roll
    # with the body, so all of the mass, at the total CG height)
    roll_gain = 1.0 / (1.0 - m * GRAVITY * h / (k_front + k_rear))
    k_drag = 0.5 * v.aero.air_density * v.aero.drag_area
    h_aero = v.aero.centre_height
    iw = v.wheel.spin_inertia
    static = v.static_wheel_loads
    r = ay / speed
    scale = mu / v.wheel.mu_test

    def forces(x):
        vy, delta, torque = x[0], x[1], x[2]
        kappa = np.asarray(x[3:7])
        d = delta * steered
        c, s = np.cos(d), np.sin(d)
        vxi, vyi = speed - r * ys, vy + r * xs
        vxw, vyw = c * vxi + s * vyi, -s * vxi + c * vyi
        alpha = np.arctan2(vyw, np.abs(vxw))
        vh = math.hypot(speed, vy)
        dx, dy = -k_drag * vh * speed, -k_drag * vh * vy
        a_x = ax - vy * r
        my = mx = np.zeros(4)
        omega = vxw * (1.0 + kappa) / v.wheel.rolling_radius   # wheel spin [rad/s]
        for _ in range(4):  # loads <- tyre moments My, Mx (a weak, fast fixed point)
            # wheels' spin momentum: Iw sum(omega') pitches like m ax h, Iw sum(omega) r rolls
            dlong = (m * a_x * h + iw * np.sum(omega) * ax / speed - dx * (h + h_aero) - my.sum()) / l
            roll = (m * ay * h + iw * np.sum(omega) * r + mx.sum()) * roll_gain
            dlat = np.array([share * roll / bf, (1.0 - share) * roll / br])
            fz = (static + np.array([-dlong, -dlong, dlong, dlong]) / 2
                  + np.array([-dlat[0], dlat[0], -dlat[1], dlat[1]]))
            o = tyre.evaluate(fz, kappa, side * alpha, 0.0, 0.0, vxw, use_mode=use_mode,
                              mu_scale_x=scale, mu_scale_y=scale)
            my, mx = o["My"], side * o["Mx"]
        fx, fy, mz = o["Fx"], side * o["Fy"], side * o["Mz"]
        fxb, fyb = c * fx - s * fy, s * fx + c * fy
        res = np.empty(7)
        res[0] = (fyb.sum() + dy - m * ay) / (m * GRAVITY)
        res[1] = ((xs * fyb - ys * fxb).sum() + mz.sum() - iz * yaw_acceleration) / (m * GRAVITY * l)
        res[2] = (fxb.sum() + dx - m * a_x) / (m * GRAVITY)
        res[3:7] = (driven * torque - o["Rl"] * fx + my - iw * ax / o["Re"]) / (m * GRAVITY * 0.1)
        return res, (vy, delta, torque, fz, fx, fy, mz, kappa, alpha)

    from scipy.optimize import fsolve   # 0.8 s to import: only when a steady state is solved

    bike = bicycle_model(v, tyre, aligning=True)
    delta0 = (l + bike.understeer_gradient * speed**2) * r / speed
    x0 = np.array([r * lr - m * lf * ay * speed / (bike.c_rear * l), delta0, 0.0, 0, 0, 0, 0])
    sol, info, ok, msg = fsolve(lambda x: forces(x)[0], x0, xtol=1e-13, full_output=True)
    if ok != 1 or np.max(np.abs(forces(sol)[0])) > 1e-9:
        raise RuntimeError(f"steady_cornering did not converge at {speed} m/s, ay {ay}: {msg}")
    vy, delta, torque, fz, fx, fy, mz, kappa, alpha = forces(sol)[1]
    return SteadyCornering(speed, ay, ax, float(delta), r, float(vy), float(torque), fz, fx, fy,
                           mz, kappa, alpha, l)


def quasi_static_understeer_gradient(vehicle: VehicleSpec, tyre: MagicFormulaTyre, *,
                                     radius: float | None = None, speed: float | None = None,
                                     ay_range: tuple[float, float] = (0.5, 2.0), ax: float = 0.0,
                                     n: int = 7, **kw) -> float:
    """ISO 4138 understeer gradient [rad/(m/s^2)] of :func:`steady_cornering`: the slope of
    delta - atan(L r / vx) against ay, fitted by least squares (as
    ``vehsim.manoeuvres.iso4138.understeer_gradient``) over ``n`` points of ``ay_range``,
    either on a circle of ``radius`` [m] (speed sqrt(ay R); with ``ax`` the speed ramp of
    the constant-radius method, whose yaw acceleration ax / R is included) or at constant
    ``speed`` [m/s]. ``kw`` go to :func:`steady_cornering`."""
    if (radius is None) == (speed is None):
        raise ValueError("give either radius or speed")
    ays = np.linspace(ay_range[0], ay_range[1], n)
    u = []
    for a in ays:
        if radius is not None:
            s = steady_cornering(vehicle, tyre, math.sqrt(a * radius), a, ax=ax,
                                 yaw_acceleration=ax / radius, **kw)
        else:
            s = steady_cornering(vehicle, tyre, speed, a, ax=ax, **kw)
        u.append(s.understeer_angle)
    return float(np.polyfit(ays, u, 1)[0])
