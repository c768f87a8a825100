"""Actuators: in-wheel motors, friction brakes, steering servos, as pure array kernels.

All states advance once per physics step with exact discretisations, so they are stable for
any time constant at any step:

* motor torque: first-order lag 1/(tau s + 1) (seed 000 eq 9) as the exact exponential
  update, or a second-order lag wn^2/(s^2 + 2 zeta wn s + wn^2) (seed 001 eq 10 is the case
  zeta = 1/sqrt(2), wn = 1/(sqrt(2) xi)) by its zero-order-hold transition matrix;
* the commanded torque is first limited by the torque-speed envelope: constant torque up to
  the base speed, constant power above it, with separate motoring and regenerative limits;
  a negative (braking) demand is regenerative: its limit fades linearly to zero below the
  regen fade speed (vehicle ``motor.regen_fade_speed``, m/s at the rolling radius), as a real inverter's regen
  does, so a stopped wheel is never driven backwards. Reverse driving is not modelled (no
  gear selector in the command): a negative demand never motors a wheel rolling backwards;
  a positive demand on a wheel rolling backwards brakes it with the regenerative limits;
* the delivered torque is scaled by the fault factor eta_i(t) in [0, 1] of a fault schedule
  (seed 003: eta = 1 healthy, 0 total loss);
* brake pressure: first-order lag; torque capacity = gain [N m/bar] x pressure. The torque
  itself is MuJoCo dry friction on the spin joint (``dof_frictionloss``), so a brake holds a
  stopped wheel without chatter and can never drive it backwards;
* steering: each steered wheel follows its target with a rate limit, then an angle limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehsim.jitcache import numba  # numba, with the kernel cache keyed to this source
from vehsim.vehicle import VehicleSpec, WHEELS, steer_limits

# Layout of the packed motor parameter vector.
(M_TMAX, M_PMAX, M_TREGEN, M_PREGEN, M_ORDER, M_A1, M_P00, M_P01, M_P10, M_P11, M_G0, M_G1,
 M_WFADE) = range(13)
N_MOTOR_PAR = 13


@dataclass(frozen=True)
class FaultEvent:
    """From ``time`` [s] on, motor ``wheel`` delivers ``eta`` times its torque."""

    time: float
    wheel: int
    eta: float


def pack_motor(vehicle: VehicleSpec, dt: float,
               regen_fade_speed: float | None = None) -> np.ndarray:
    """Motor parameters at the wheel (torques times gear ratio) with the discrete lag for ``dt``
    and the regen fade wheel speed [rad/s] = ``regen_fade_speed`` [m/s] / rolling radius
    (default: the vehicle's ``motor.regen_fade_speed``)."""
    m = vehicle.motor
    if regen_fade_speed is None:
        regen_fade_speed = m.regen_fade_speed
    if regen_fade_speed < 0:
        raise ValueError(f"regen_fade_speed must be >= 0 m/s; got {regen_fade_speed}")
    p = np.zeros(N_MOTOR_PAR)
    p[M_TMAX] = m.max_torque * m.gear_ratio
    p[M_PMAX] = m.max_power
    p[M_TREGEN] = m.regen_torque * m.gear_ratio
    p[M_PREGEN] = m.regen_power
    p[M_ORDER] = m.order
    p[M_A1] = 1.0 - math.exp(-dt / m.time_constant)
    # Second order: x = [T, dT/dt], dx/dt = A x + B u, exact ZOH over dt.
    wn, z = m.natural_frequency, m.damping_ratio
    a = np.array([[0.0, 1.0], [-wn * wn, -2.0 * z * wn]])
    b = np.array([0.0, wn * wn])
    big = np.zeros((3, 3))
    big[:2, :2], big[:2, 2] = a * dt, b * dt
    from scipy.linalg import expm     # 0.2 s of import: only when a plant is built

    e = expm(big)
    p[M_P00], p[M_P01], p[M_P10], p[M_P11] = e[0, 0], e[0, 1], e[1, 0], e[1, 1]
    p[M_G0], p[M_G1] = e[0, 2], e[1, 2]
    p[M_WFADE] = regen_fade_speed / vehicle.wheel.rolling_radius
    return p


def pack_faults(events: tuple[FaultEvent, ...] | list[FaultEvent]) -> np.ndarray:
    """(n, 3) array of [time, wheel, eta] sorted by time, ties kept in the given order
    (the later wins); at least one row for numba."""
    rows = sorted(((e.time, float(e.wheel), e.eta) for e in events), key=lambda r: r[0])
    return np.array(rows if rows else [[math.inf, 0.0, 1.0]], dtype=float)


@numba.njit(cache=True)
def fault_factors(t, faults, eta):
    """eta[i] = fault factor of motor i at time t [s] (last event at or before t wins)."""
    for i in range(4):
        eta[i] = 1.0
    for k in range(faults.shape[0]):
        if faults[k, 0] <= t:
            eta[int(faults[k, 1])] = faults[k, 2]


@numba.njit(cache=True)
def motor_envelope(torque_cmd, omega, p):
    """Torque at the wheel [N m] the motor can deliver at wheel speed ``omega`` [rad/s].

    A positive demand motors a wheel rolling forwards (or standing) with the motoring limits
    and brakes one rolling backwards with the regenerative ones; a negative demand is
    regenerative braking: regenerative limits times min(omega / omega_fade, 1), zero at and
    below standstill (see the module notes). Each limit is the lesser of the peak torque and
    power / speed.
    """
    w = abs(omega)
    if torque_cmd >= 0.0 and omega >= 0.0:
        t_lim = p[M_TMAX]
        if w * t_lim > p[M_PMAX]:
            t_lim = p[M_PMAX] / w
    else:
        t_lim = p[M_TREGEN]
        if w * t_lim > p[M_PREGEN]:
            t_lim = p[M_PREGEN] / w
        if torque_cmd < 0.0:
            if omega <= 0.0:
                t_lim = 0.0
            elif omega < p[M_WFADE]:
                t_lim *= omega / p[M_WFADE]
    return min(max(torque_cmd, -t_lim), t_lim)


@numba.njit(cache=True)
def advance_motor(torque, torque_rate, target, p):
    """Advance motor torques (4,) [N m] and their rates (4,) one step towards ``target`` (4,)."""
    for i in range(4):
        if p[M_ORDER] == 1.0:
            torque[i] += p[M_A1] * (target[i] - torque[i])
            torque_rate[i] = 0.0
        else:
            t0, t1 = torque[i], torque_rate[i]
            torque[i] = p[M_P00] * t0 + p[M_P01] * t1 + p[M_G0] * target[i]
            torque_rate[i] = p[M_P10] * t0 + p[M_P11] * t1 + p[M_G1] * target[i]


@numba.njit(cache=True)
def advance_lag(state, target, a):
    """First-order lag, exact: x += (1 - exp(-dt/tau)) (target - x); ``a`` = 1 - exp(-dt/tau)."""
    for i in range(state.shape[0]):
        state[i] += a * (target[i] - state[i])


@numba.njit(cache=True)
def advance_steer(angle, target, max_angle, max_rate, dt):
    """Rate-limited, then angle-limited, road-wheel steering servos (4,) [rad]."""
    for i in range(4):
        step = max(min(target[i] - angle[i], max_rate[i] * dt), -max_rate[i] * dt)
        angle[i] = max(min(angle[i] + step, max_angle[i]), -max_angle[i])


@dataclass(frozen=True)
class ActuatorSet:
    """Everything the step kernel needs about the actuators, packed for numba."""

    motor: np.ndarray         # packed motor parameters (pack_motor)
    driven: np.ndarray        # (4,) 1.0 where a wheel has a motor
    brake_gain: np.ndarray    # (4,) N m/bar
    brake_a: float            # 1 - exp(-dt / tau_brake)
    max_pressure: float       # bar
    steer_max: np.ndarray     # (4,) rad
    steer_rate: np.ndarray    # (4,) rad/s
    faults: np.ndarray        # (n, 3) fault schedule

    @classmethod
    def from_vehicle(cls, vehicle: VehicleSpec, dt: float, faults=()) -> "ActuatorSet":
        ang, rate = steer_limits(vehicle.steering)
        return cls(
            motor=pack_motor(vehicle, dt),
            driven=vehicle.motor.wheel_mask,
            brake_gain=vehicle.brake.gains,
            brake_a=1.0 - math.exp(-dt / vehicle.brake.time_constant),
            max_pressure=vehicle.brake.max_pressure,
            steer_max=ang,
            steer_rate=rate,
            faults=pack_faults(faults),
        )


__all__ = ["ActuatorSet", "FaultEvent", "WHEELS", "advance_lag", "advance_motor", "advance_steer",
           "fault_factors", "motor_envelope", "pack_faults", "pack_motor"]
