r"""Maximum transmissible torque estimation (MTTE, Yin, Oh & Hori 2009; seed 002 eqs 2.18-2.20,
section 3.3): a per-wheel torque limit from the tyre force the wheel's own spin balance implies.

A layer after the allocation (ActuatorCommand -> ActuatorCommand). No vehicle speed, no slip,
no friction estimate: only the wheel's torque and acceleration. For each wheel, in the
direction s = sgn T* of its commanded motor torque T* (driving s = +1, braking s = -1: mirror
images; brake pressures and steer pass through), on the quarter vehicle of
:mod:`controllers.common.wheel_dynamics` (J omega_dot = T - r F_d, M V_dot = F_d - F_dr,
V_w = r omega), the seed's garbled equations reconstructed in their standard forms:

    (2.18)  F_d   = T / r - J V_w_dot / r^2 = (T - J omega_dot) / r        tyre force [N]
    (2.19)  alpha = V_dot / V_w_dot = ((F_d - F_dr) / M) / ((T_max - r F_d) r / J)
    (2.20)  T_max = (J / (alpha M r^2) + 1) r F_d                           (F_dr = 0, as Yin)

(2.20) is (2.19) solved for T_max with the drag ignored: the torque at which the wheel would
accelerate 1 / alpha times as fast as the body the force F_d moves. Here

* T, omega_dot: the *measured* wheel torque (:func:`measured_wheel_torque`: ``motor_torque`` net
  of the friction brake at the measured pressure) and the frame's ``wheel_accel``, through the
  same first-order low-pass tau_f (exact exponential). Not this layer's output: (2.18) is the
  spin balance, which holds for the torque acting on the wheel; the command leads it by the
  motor lag (F_d would be wrong by (T_cmd - T) / r in every transient, out of phase with
  omega_dot) and knows nothing of a motor that does not deliver. Torque and wheel speed are
  sampled together, so one filter keeps them in phase (the seed's reason for the torque LPF),
  and as the filter is linear F_d is exactly the low-passed tyre force. Before the first torque
  sample the layer's own last output stands in.
* M: :func:`~controllers.common.wheel_dynamics.equivalent_mass` of the filtered torques.
* gain compensation (``rate_gain`` K_r): T_max += K_r max(s dT*_f / dt, 0), T*_f the demand
  through the same filter. K_r = tau_f + tau_motor restores exactly what a ramp's estimate lags.
  Default 0: with the default start-up the limit only acts on a slipping wheel, where the
  demand's rate says nothing of the estimate's lag and the term only adds torque the tyre
  cannot carry, J / (alpha M r^2) being only 4 % of it (tests/test_mtte.py, 100 N m/s ramp past
  the grip: slip 0.15 at 8 s with K_r 0; naive with K_r 0.04 s follows the ramp in adhesion
  but runs to slip 0.46 by 6 s).
* output: s min(|T*|, max(T_max, 0)) while the limit is *armed* (below), else T*.

What alpha does (derived here): with the torque at T_max the wheel accelerates at V_dot /
alpha, so V_w - V / alpha stays constant and in driving the slip 1 - V / V_w tends to 1 - alpha
as the car gathers speed, on any mu-slip curve (F_d only sets the torque level); V_w - V never
shrinks, so slip gained before the limit acts is worked off only as the speed grows, like 1 / t
from rest (the seed: "a delay that produces significant slip will take much longer to
converge"). alpha 0.9 aims at slip 0.1, the seed's optimum (figure 3.24 converges to its MF
peak at 0.1). alpha >= 1 holds or shrinks V_w - V (the seed's stability condition alpha > 1)
but then the limit can only stay or fall in adhesion (c <= 1, below). F_d is the spin balance's
force, so it includes the rolling-resistance moment M_rr, which does not move the car (Yin's
F_dr, omitted): V_w_dot / V_dot is then (1 + M_rr / (r F)) / alpha, 1.02 / alpha on dry, 1.19 /
alpha on ice (the plant's spinning wheel: M_rr 14.5 N m against r F_x 77 N m). Braking with
alpha < 1 lets the wheel slow 1 / alpha times faster than the car: its slip grows slowly as the
car slows (a traction controller; ABS is traction/slip_control.py).

**The start-up problem** (seed 002 3.3.1) and the fix (``start_up``). While the tyre adheres
r omega_dot = V_dot, so F_d = M r T / (J + M r^2) and (2.20) gives

    T_max = c T,   c = (J + alpha M r^2) / (alpha (J + M r^2))     (1.0035 on seed000_ev, alpha 0.9)

barely above the torque: limited from the start, the output grows only by c per filter and motor
delay, exponentially with a time constant (tau_f + tau_m) / (c - 1) ~ 11 s, from whatever the
gain compensation or noise lets through (nothing at all without either). ``naive`` reproduces it;
``delayed`` is the seed's switch at ``switch_on_time``; ``adhesion`` (default) arms each wheel
only once its tyre leaves adhesion, i.e. it accelerates faster than the adhesion inertia
J + M r^2 (:func:`~controllers.common.wheel_dynamics.adhesion_inertia`, eq 2.17 at lambda = 0)
allows for its torque -- the apparent inertia has dropped (Hori's observation):

    s omega_dot_f > (1 + arm_margin) s T_f / (J + M r^2) + arm_accel.

F_d is then the force the road carried as the tyre saturated; the filters run all the time, so
the armed limit starts from it (the latch is the filter state) and follows (2.20) from there. A
wheel disarms when the demand has fitted under its limit for ``disarm_time`` (the road grips
again, or the driver asks less), or at once when the demand changes direction or is zero. While
disarmed the demand passes bit for bit: MTTE is neutral in adhesion (c ~ 1) and not needed there.

What the fix does not cure (measured, tests/test_mtte.py and the full-car launch on ice): a
wheel that re-adheres while armed is in the start-up situation again, its limit creeping by c
per filter-and-motor delay (at most 9 %/s; measured 3 %/s). It happens when the tyre saturates within a few ms of a torque step: the wheel
arms while F_d (30 ms filter) has seen little of the force yet, the limit cuts below the grip,
the wheel re-adheres and creeps from there (seed000_ev on ice from rest: the front wheels
re-adhere near 90 N m of some 158 N m and creep to about 125 N m by 3 s; the quarter car at 10
m/s, 400 N m on mu 0.3: 45 -> 49 N m of 68 in 3 s). While creeping the wheel adheres, which on
ice still beats a spinning tyre (which keeps about half its peak force: 77 of 158 N m). A
downward bias of more than c - 1 in the measured torque makes such a limit decay instead: a
zero-mean pressure noise clipped at zero is one (0.2 bar on a 25 N m/bar brake: 2 N m), hence
``pressure_deadband``; a motor-torque sensor reading 1 % low would be another. Re-applying the
torque of an armed wheel that adheres again was tried (by an adhesion model of the wheel speed,
or by the absence of excess acceleration): each re-application ends in a departure that the
lagging F_d lets run into deep slip on ice, which MTTE then cannot take back (above), and the
launch was slower (1.52 - 1.61 m/s against 1.71 at 3 s); it is not part of the fix.

**Coordination**: the limited total wheel torques are scaled by
:func:`~controllers.traction.coordination.yaw_moment_scale` against the upstream ones at
``yaw_moment_limit`` (motor torque and pressure of a wheel both by its factor).

One tuning, by reason, for every case:

* alpha 0.9: slip 1 - alpha = 0.1, above. K_r 0, above.
* tau_f 0.03 s: above the motor lag (10 ms on the shipped vehicles) as Yin's stability analysis
  asks (three times), and it averages the wheel-acceleration noise (a 16384-count encoder read
  every 1 ms is quantised to 0.38 rad/s: 383 rad/s^2 steps in omega_dot) to 3.9 rad/s^2 rms (14
  peak), while following a tyre's saturation within tens of ms.
* arm_margin 0.5, arm_accel 20 rad/s^2: an adhering wheel accelerates at T / (J + M r^2) up to
  model errors (mass share, a lighter car: tens of percent, the margin) and what the other
  wheels or a grade add (at 0.6 g an undriven wheel turns up at 18 rad/s^2), above the noise
  (5 sigma): 20 rad/s^2, 6.5 m/s^2 at the rim. A spinning wheel exceeds it by (T - r F) / J, 100 -
  300 rad/s^2 on ice.
* disarm_time 0.1 s: several tau_f, so the limit has settled before the demand is judged to fit.
* pressure_deadband 1 bar: 5 sigma of the production sensor's 0.2 bar noise.
* yaw_moment_limit 1000 N m: with the steering held straight (no driver correction), stopping from 100 km/h
  on split mu (dry / snow) under slip control, 2500 N m (what 1 deg of road-wheel counter-steer
  balances, 144 kN/rad x 0.0175 x 1.015 m on seed000_ev) spins seed000_ev, 1000 N m turns it by
  0.21 rad and stops it in 64.6 m, 300 N m by 0.04 rad in 76.3 m (measured): the classic
  yaw-moment trade of stopping distance for heading, set for the driver who does not correct
  (the value of traction/slip_control.py, so the traction layers are interchangeable); inf: off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.wheel_dynamics import (
    NominalWheel,
    adhesion_inertia,
    equivalent_mass,
    friction_force,
    wheel_torque,
)
from controllers.passthrough import CommandFromDriver
from controllers.traction.coordination import yaw_moment_scale
from vehsim.ecu_api import (
    ActuatorCommand,
    DriverDemand,
    PluginContext,
    RateOptions,
    Signal,
    param,
)

START_UP = ("naive", "delayed", "adhesion")


@dataclass(frozen=True, kw_only=True)
class MtteOptions(RateOptions):
    rate_hz: float = param(1000.0, unit="Hz", lo=0.1, hi=10000.0,
                           doc="update rate (in-wheel motors respond within ms; the limit acts per ms)")
    alpha: float = param(0.9, unit="-", lo=0.1, hi=2.0,
                         doc="relaxation factor V_dot / V_w_dot (eq 2.19); driving slip tends to 1 - alpha")
    filter_time_constant: float = param(0.03, unit="s", lo=0.0, hi=1.0,
                                        doc="tau_f: low-pass of torque, wheel acceleration and demand "
                                            "(keep it above the motor lag)")
    rate_gain: float = param(0.0, unit="s", lo=0.0, hi=1.0,
                             doc="K_r: T_max += K_r x demand rate (tau_f + motor lag: a ramp's lag; 0: off)")
    yaw_moment_limit: float = param(1000.0, unit="N m", lo=0.0, hi=math.inf, finite=False,
                                    doc="largest yaw moment the limits may add (inf: off)")
    start_up: str = param("adhesion", choices=START_UP,
                          doc="naive: limit from the start; delayed: from switch_on_time; "
                              "adhesion: per wheel once its tyre leaves adhesion")
    switch_on_time: float = param(1.0, unit="s", lo=0.0, hi=1e5, doc="start_up = delayed: the limit acts from here")
    arm_margin: float = param(0.5, unit="-", lo=0.0, hi=100.0,
                              doc="adhesion: relative excess over T / (J + M r^2) that arms the limit")
    arm_accel: float = param(20.0, unit="rad/s^2", lo=0.0, hi=1e5,
                             doc="adhesion: absolute excess wheel acceleration that arms the limit")
    disarm_time: float = param(0.1, unit="s", lo=0.0, hi=100.0,
                               doc="adhesion: the demand fits under the limit this long: disarm")
    pressure_deadband: float = param(1.0, unit="bar", lo=0.0, hi=50.0,
                                     doc="measured brake pressure up to this counts as none")


def transmissible_torque(friction: float, inertia: float, radius: float, mass: float, alpha: float) -> float:
    """Eq 2.20: T_max = (J / (alpha M r^2) + 1) r F_d [N m] from the tyre force F_d [N], the
    wheel's spin inertia J [kg m^2], radius r [m], equivalent mass M [kg], alpha [-]."""
    return (inertia / (alpha * mass * radius * radius) + 1.0) * radius * friction


def adhesion_gain(inertia: float, radius: float, mass: float, alpha: float) -> float:
    """c = T_max / T while the tyre adheres (module notes): (J + alpha M r^2) / (alpha (J + M r^2))."""
    mr2 = mass * radius * radius
    return (inertia + alpha * mr2) / (alpha * (inertia + mr2))


def measured_wheel_torque(sensors, brake_gain: np.ndarray, deadband: float, fallback: list) -> list:
    """The measured torque on each wheel's spin [N m] (list of 4):
    :func:`~controllers.common.wheel_dynamics.wheel_torque` of the measured motor torques and
    pressures, a pressure up to ``deadband`` [bar] counting as 0 (sensor noise, not a brake);
    a non-finite sample (none yet) is replaced by ``fallback``'s value."""
    pressure = sensors.brake_pressure
    if max(pressure.tolist()) > deadband:
        torque = wheel_torque(sensors.motor_torque, np.where(pressure > deadband, pressure, 0.0),
                              sensors.wheel_speed, brake_gain).tolist()
    else:
        torque = sensors.motor_torque.tolist()          # wheel_torque with no brake: the same values
    return [q if math.isfinite(q) else f for q, f in zip(torque, fallback)]


class YawCoordination:
    """The coordination step both traction layers share (module notes): factors for limited
    motor torques against the upstream command, skipping the numpy call when it cannot bind."""

    def __init__(self, ctx: PluginContext, limit: float):
        self.wheel = NominalWheel.from_calibration(ctx.calibration)
        self.y = np.asarray(ctx.calibration.wheel_xy[:, 1], float).copy()
        self.limit = limit
        self._lever = (-self.y / self.wheel.radius).tolist()    # d Mz / d T_i [1/m]

    def factors(self, requested: list, out: list, upstream: ActuatorCommand, wheel_speed) -> np.ndarray | None:
        """k (4,) for ``out`` [N m] against ``requested``, or None when every factor is 1.
        Both carry the upstream pressure, so the added yaw moment is that of out - requested."""
        if out == requested or not math.isfinite(self.limit):
            return None
        excess = sum(g * (o - q) for g, o, q in zip(self._lever, out, requested))
        if abs(excess) <= self.limit * (1.0 - 1e-9):
            return None
        w = self.wheel
        intended = wheel_torque(upstream.torque, upstream.brake_pressure, wheel_speed, w.brake_gain)
        limited = wheel_torque(np.array(out), upstream.brake_pressure, wheel_speed, w.brake_gain)
        return yaw_moment_scale(intended, limited, self.y, w.radius, self.limit)

    @staticmethod
    def command(out: list, scale, upstream: ActuatorCommand) -> ActuatorCommand:
        torque, pressure = np.array(out), upstream.brake_pressure
        if scale is not None:
            torque, pressure = torque * scale, pressure * scale
        return ActuatorCommand(torque=torque, brake_pressure=pressure, steer_front=upstream.steer_front,
                               steer_rear=upstream.steer_rear)


ONES = np.ones(4)
ONES.flags.writeable = False


class MaxTransmissibleTorque:
    """Seed 002 / Yin et al. 2009: per-wheel MTTE torque limit with a start-up fix (module notes)."""

    Options = MtteOptions
    INPUTS = ()
    SIGNALS = (
        Signal("friction_force", "N", "F_d, eq 2.18 from the filtered torque and wheel acceleration", per_wheel=True),
        Signal("torque_limit", "N m", "T_max (eq 2.20, + gain compensation), signed as the demand; it acts "
               "while armed", per_wheel=True),
        Signal("armed", "-", "1 while the limit acts on the wheel", per_wheel=True),
        Signal("yaw_scale", "-", "yaw-moment coordination factor applied to the wheel", per_wheel=True),
    )
    ACCEPTS = (ActuatorCommand, DriverDemand)     # a DriverDemand: the pass-through's command
    PRODUCES = ActuatorCommand

    def __init__(self, options: MtteOptions = MtteOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        self._as_command = CommandFromDriver(ctx)
        o = self.options
        self._yaw = YawCoordination(ctx, o.yaw_moment_limit)
        w = self._yaw.wheel
        self._period, self._inertia, self._mass = ctx.period, w.inertia, w.mass
        self._radii = w.radius.tolist()
        tau = o.filter_time_constant
        self._keep = math.exp(-ctx.period / tau) if tau > 0.0 else 0.0      # exact first-order pole
        self._tf, self._af, self._df = [0.0] * 4, [0.0] * 4, [0.0] * 4       # filtered T, omega_dot, T*
        self._out = [0.0] * 4
        self._armed = [o.start_up == "naive"] * 4
        self._fit = [0.0] * 4          # how long the demand has fitted under the armed limit [s]
        self._sign = [0.0] * 4

    def update(self, t, sensors, inputs, upstream: ActuatorCommand, demand):
        upstream = self._as_command(upstream)
        o = self.options
        keep, period, armed, tf, af, df = self._keep, self._period, self._armed, self._tf, self._af, self._df
        gain = 1.0 - keep
        measured = measured_wheel_torque(sensors, self._yaw.wheel.brake_gain, o.pressure_deadband, self._out)
        for i, a in enumerate(sensors.wheel_accel.tolist()):      # the in-phase low-passes of T and omega_dot
            tf[i] = keep * tf[i] + gain * measured[i]
            if math.isfinite(a):
                af[i] = keep * af[i] + gain * a
        mass = equivalent_mass(tf, self._mass)
        radius = self._yaw.wheel.radius
        force = friction_force(tf, af, self._inertia, radius).tolist()                    # eq 2.18
        adhesion = o.start_up == "adhesion"
        j_adh = adhesion_inertia(self._inertia, radius, mass).tolist() if adhesion and not all(armed) else None
        requested = upstream.torque.tolist()
        out, limit_log = [0.0] * 4, [0.0] * 4
        for i, (q, m, r) in enumerate(zip(requested, mass.tolist(), self._radii)):
            s = 1.0 if q > 0.0 else (-1.0 if q < 0.0 else 0.0)
            d_prev = df[i]
            df[i] = d = keep * d_prev + gain * q
            t_max = s * transmissible_torque(force[i], self._inertia, r, m, o.alpha)        # eq 2.20
            if o.rate_gain > 0.0:
                t_max += o.rate_gain * max(s * (d - d_prev) / period, 0.0)
            t_max = max(t_max, 0.0)
            mag = abs(q)
            if adhesion:
                armed[i] = self._arming(i, s, mag, t_max, j_adh)
            elif o.start_up == "delayed":
                armed[i] = t >= o.switch_on_time
            self._sign[i] = s
            limit_log[i] = s * t_max
            out[i] = s * min(mag, t_max) if armed[i] else q
        self._out = out
        scale = self._yaw.factors(requested, out, upstream, sensors.wheel_speed)
        log = np.array([force, limit_log, armed], float)
        return self._yaw.command(out, scale, upstream), {
            "friction_force": log[0], "torque_limit": log[1], "armed": log[2],
            "yaw_scale": ONES if scale is None else scale}

    def _arming(self, i: int, s: float, demand: float, t_max: float, j_adh) -> bool:
        """start_up = adhesion: wheel i's armed state after this update (module notes)."""
        o = self.options
        if s == 0.0 or s != self._sign[i]:
            self._fit[i] = 0.0
            return False
        if not self._armed[i]:
            excess = s * self._af[i] - (1.0 + o.arm_margin) * s * self._tf[i] / j_adh[i]
            return excess > o.arm_accel
        self._fit[i] = self._fit[i] + self._period if demand <= t_max else 0.0
        if self._fit[i] >= o.disarm_time - 1e-12:
            self._fit[i] = 0.0
            return False
        return True
