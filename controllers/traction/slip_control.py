r"""Per-wheel slip-target control for braking (ABS) and traction, blending regeneration first.

A layer after the allocation (ActuatorCommand -> ActuatorCommand). Seed 002 section 2.5: "torque
applied to the vehicle should be modulated to maintain the maximum friction force at the wheel";
the electric motor responds in about 1 ms, a hydraulic ABS in 55-130 ms (text after eq 2.15),
so the motor is the fast actuator and the friction brake the strong one.

Per wheel i (fl fr rl rr), with the upstream command's motor torque T_m and pressure p:

    T_dem  = T_m - k_b p                 total wheel torque the layers above ask for [N m]
                                         (k_b the brake gain [N m/bar]; + driving, - braking)
    s      = sgn T_dem,  Q_dem = |T_dem| torque magnitude, in the direction of the demand
    lambda = s kappa                     slip magnitude in that direction (ISO slip ``kappa``,
                                         the bound input: + driving, - braking)
    e      = lambda* - lambda            slip error (+: room for more torque)

**Target slip lambda*** (option ``target``). ``utilisation`` (default): the optimum slip of the
ECU's own Magic Formula (:mod:`controllers.common.magic_formula`: the peak of Fx in the demand's
direction, tabulated at reset over load and friction) at the wheel's load
(:func:`controllers.common.planar.wheel_loads`, eq 5, from the pitch-compensated accelerometer)
and at the road friction the wheel is using: mu_u = |F_d| / D_x1(F_z), F_d the tyre force of
the spin balance (seed 002 eq 2.18, :func:`controllers.common.wheel_dynamics.friction_force`,
from the applied torque and the measured wheel acceleration, low-passed by
``force_time_constant``), D_x1 the MF's peak force per unit road friction (4.E12-4.E13). Why:
the MF's peak slip moves nearly in proportion to mu (ECU tyre at 4.5 kN: 0.127 at mu 1, 0.037 at
mu 0.3), so a fixed target either wastes grip on dry or runs far past the peak on snow (measured
in tests/test_slip_control.py), and no friction estimator is needed: while the wheel is limited
its tyre works near the road's peak, so mu_u is the road's friction. The friction the target
uses, mu_t: while the wheel is not limited mu_t = max(LP(mu_u), mu_0), mu_0 =
``ctx.calibration.friction(mu)`` (a bound ``mu`` estimate, else the told road_mu, else 1.0: the
tyre file's own surface), so limiting starts from the high-friction optimum; while it is limited
mu_t follows mu_u through the low-pass ``friction_time_constant``, downwards only while the slip
is past its target (a wheel short of its target, recovering from an overshoot, uses less
friction than the road has: it may only raise mu_t). The fixed point lambda = lambda*(mu_u
(lambda)) is the peak: below it the force lies above the chord of the curve, so the target lies
above the slip; past it the force falls as the slip grows. ``friction``: mu_0 alone (for studies
that give the ECU the road's friction); ``fixed``: ``target_slip``. The optimum is scaled by
``target_scale`` (0.9): the ECU tyre gives 99.7 % of its peak force there (at every load and
friction of the table) while dFx/dlambda stays positive, so the tyre's own feedback stabilises
the wheel (past the peak it destabilises it at a rate r^2 |dF/dlambda| / (J V) that grows as the
car slows), and part of the lateral grip that braking at the peak costs is kept.

**Control law**: force feed-forward plus PI on e, gain-scheduled by the wheel's speed V. The
wheel spin J omega_dot = -Q + r F (braking magnitudes) gives d lambda / dt ~ (r / (J V)) (Q - r
F): with Q = r |F_d| + u the tyre's force (steep below the peak, where a PI alone would be
slow: its pole falls to K_i / (r dF/dlambda), about 2 rad/s) is cancelled and the slip is an
integrator of u with gain r / (J V); K_p = omega_c J V / r makes the loop cross over at
``bandwidth`` omega_c at every speed, K_i = omega_i K_p puts the PI zero at ``integral_corner``::

    inactive (pass-through):  Q = Q_dem
    becomes active when e < 0 (the slip passes its target): I = Q_applied - r |F_d| (bumpless)
        u = r |F_d| + I + K_p e,   Q = min(max(u, 0), Q_dem),
        I <- clip(I + K_i e T, -r |F_d|, Q_dem - r |F_d|)             (anti-windup)
    returns to pass-through when u >= Q_dem (the demand fits the tyre again)

so the controlled torque never exceeds the demand's. V is the ``vx`` input when bound
(optional), else r omega / (1 + kappa). Braking below ``min_speed`` (2 m/s) the layer passes
the demand: the wheel-speed sensor's resolution dominates a slow wheel's slip (0.124 m/s per
count with a 16384-count encoder at 1 kHz), the regeneration has faded and production ABS
switches off at walking pace; the split below still applies. Driving, a launch starts from
rest, so the law runs at every speed: K_p e = omega_c (J / r)(lambda* V - lambda V) is a
fixed-gain law on the slip speed r omega - V = lambda V, well conditioned as V -> 0, and the
slip-speed target is floored at ``min_slip_speed`` (0.25 m/s, two resolver counts at 1 kHz):
the optimum slip of ice, 0.015, is 1.5 cm/s at 1 m/s, below what the sensor resolves, and
every traction controller lets a launching wheel run a little ahead of the car.

**Split, braking** (Q the controlled brake torque): the motor's regenerative envelope at the
wheel's speed R (:func:`controllers.common.motor.torque_envelope`: regenerative torque and power
limits, fade at low speed) is used first, the friction brake for the rest::

    p_cmd = max(Q - R_f, 0) / k_b                  the slow part (friction, lag tau_b)
    T_m   = -clip(Q - k_b p_hat, 0, R)             the fast part: what the brake does not yet give

p_hat is the wheel pressure the ECU expects: the first-order lag (calibration brake time
constant) of its own past commands (``friction_estimate = "model"``, default: production units
estimate wheel pressures by a hydraulic model; the production pressure sensor is sampled at 100 Hz
with 5 ms latency, stale by up to 15 ms while the brake slews at 10^4 N m/s), or the measured
pressure (``"sensor"``). So regeneration covers the brake's lag: the total wheel torque follows Q
at the motor's speed as long as k_b p_hat lies within [Q - R, Q]. R_f = R when the wheel is not
limited; while it is limited R_f = (1 - ``regen_reserve``) R. Default 0: all of the envelope is
regenerative (energy) and the motor then holds its whole envelope as fast *reduction* authority,
which is what a wheel running past its peak needs at once, while more braking can wait for the
brake (measured on the full car: no wheel's slip below -0.45 above 3 m/s with 0, locking at 3.7
m/s with 0.5). **Driving**: the same law limits the motor torque (T_m = Q + k_b p, the upstream
pressure passing through, normally 0), within the motoring envelope.

**Coordination**: :func:`controllers.traction.coordination.yaw_moment_scale` with the demands
T_dem as intended and the limited s Q as limited, at the calibration's wheel_y and radii, limit
``yaw_moment_limit``; each wheel's Q is scaled by its factor k before the split (the same totals
as scaling motor torque and pressure by k, but the regeneration stays first: the friction brake
gives up the excess). The PI keeps its own, unscaled state, so the scale does not ratchet down.
Default 1000 N m: with the steering held straight (no driver correction), stopping from 100 km/h
on split mu (dry / snow) under slip control, 2500 N m (what 1 deg of road-wheel counter-steer
balances, 144 kN/rad x 0.0175 x 1.015 m on seed000_ev) spins seed000_ev, 1000 N m turns it by
0.21 rad and stops it in 64.6 m, 300 N m by 0.04 rad in 76.3 m (measured): the classic
yaw-moment trade of stopping distance for heading, set for the driver who does not correct; ``inf`` switches it off.

One tuning, by reason, for every case (no per-case tuning): omega_c 40 rad/s (a quarter of the
1 / tau_motor = 100 rad/s of the 10 ms motor lag, which is in the loop), omega_i 10 rad/s (a
quarter of omega_c: the PI's phase loss at crossover stays below 15 deg), force filter 10 ms
(the motor's lag: the feed-forward need not be faster than the actuator it drives; it averages
the 1 kHz wheel-acceleration noise that enters F_d through J omega_dot), friction filter 50 ms
(a few percent of mu of noise left, a mu step followed within a tenth of a second).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.brake import BrakeLagModel
from controllers.common.magic_formula import MagicFormula
from controllers.common.motor import MotorModel, lag_factor, torque_envelope
from controllers.common.planar import (
    PlanarParams,
    longitudinal_acceleration,
    wheel_loads,
)
from controllers.common.wheel_dynamics import NominalWheel, friction_force
from controllers.passthrough import CommandFromDriver
from controllers.traction.coordination import yaw_moment_scale
from vehsim.ecu_api import (
    ActuatorCommand,
    DriverDemand,
    Input,
    PluginContext,
    RateOptions,
    Signal,
    param,
)

_MU_GRID = np.linspace(0.05, 2.0, 40)        # road friction of the optimum-slip table [-]
_LOAD_GRID = np.linspace(0.1, 3.0, 30)       # wheel load / FNOMIN of the tables [-]
_SLIP_GRID = np.linspace(0.0, 0.4, 401)      # |slip| searched for the peak [-] (mu 2: 0.25)
_MU0, _DMU, _LOAD0, _DLOAD = 0.05, 0.05, 0.1, 0.1   # the grids' starts and steps, as floats


@dataclass(frozen=True, kw_only=True)
class SlipControlOptions(RateOptions):
    rate_hz: float = param(1000.0, unit="Hz", lo=0.1, hi=10000.0,
                           doc="update rate (the motor responds in ~1 ms: seed 002, after eq 2.15)")
    target: str = param("utilisation", choices=("utilisation", "friction", "fixed"),
                        doc="target slip: MF optimum at the friction the wheel uses, at the calibration's "
                            "friction, or the fixed target_slip")
    target_slip: float = param(0.1, unit="-", lo=0.005, hi=0.6, doc="|slip| target when target = fixed")
    target_scale: float = param(0.9, unit="-", lo=0.2, hi=1.5, doc="fraction of the MF optimum slip aimed at")
    friction_time_constant: float = param(0.05, unit="s", lo=0.0, hi=5.0,
                                          doc="low-pass of the friction utilisation |F_d| / D_x1")
    force_time_constant: float = param(0.01, unit="s", lo=0.0, hi=1.0,
                                       doc="low-pass of the tyre force F_d of the feed-forward")
    bandwidth: float = param(40.0, unit="rad/s", lo=0.1, hi=1000.0, doc="omega_c: slip-loop crossover")
    integral_corner: float = param(10.0, unit="rad/s", lo=0.0, hi=1000.0, doc="omega_i: K_i = omega_i K_p")
    regen_reserve: float = param(0.0, unit="-", lo=0.0, hi=1.0,
                                 doc="share of the regenerative envelope kept as fast headroom while limiting")
    friction_estimate: str = param("model", choices=("model", "sensor"),
                                   doc="friction-brake torque the motor complements: lag model of the "
                                       "commands, or the measured pressure")
    min_speed: float = param(2.0, unit="m/s", lo=0.0, hi=30.0, doc="braking below this speed the demand passes")
    min_slip_speed: float = param(0.25, unit="m/s", lo=0.0, hi=5.0,
                                  doc="driving: the slip-speed target's floor (target >= this / V)")
    yaw_moment_limit: float = param(1000.0, unit="N m", lo=0.0, hi=math.inf, finite=False,
                                    doc="largest yaw moment the limits may add (inf: off)")


def optimum_slip_table(mf: MagicFormula, fnomin: float, sign: float) -> np.ndarray:
    """|slip| of the peak of s Fx [-] over (_LOAD_GRID x fnomin [N], _MU_GRID) for the
    direction ``sign`` (+1 driving, -1 braking): a (loads, mus) table, parabola-refined."""
    fz = (_LOAD_GRID * fnomin)[:, None, None]
    mu = _MU_GRID[None, :, None]
    k = _SLIP_GRID[None, None, :]
    fx = sign * mf.forces(fz, sign * k, 0.0 * k, mu)[0]
    j = np.clip(np.argmax(fx, axis=2), 1, len(_SLIP_GRID) - 2)
    a, b, c = (np.take_along_axis(fx, (j + d)[..., None], axis=2)[..., 0] for d in (-1, 0, 1))
    den = a - 2.0 * b + c
    shift = np.where(den < 0.0, 0.5 * (a - c) / np.where(den < 0.0, den, -1.0), 0.0)
    return _SLIP_GRID[j] + shift * (_SLIP_GRID[1] - _SLIP_GRID[0])


def _cell(x: float, x0: float, dx: float, n: int) -> tuple[int, float]:
    """Index and fraction of ``x`` on a uniform grid of ``n`` points from x0 by dx, clamped."""
    u = min(max((x - x0) / dx, 0.0), n - 1.000001)
    i = int(u)
    return i, u - i


def table_lookup(table, load: float, mu: float) -> float:
    """Bilinear interpolation of a (_LOAD_GRID, _MU_GRID) table (nested lists) at a relative
    load [-] and a friction [-], clamped to the grid (a scalar: four wheels cost less as floats)."""
    i, fi = _cell(load, _LOAD0, _DLOAD, len(_LOAD_GRID))
    j, fj = _cell(mu, _MU0, _DMU, len(_MU_GRID))
    a, b = table[i], table[i + 1]
    return ((a[j] * (1.0 - fj) + a[j + 1] * fj) * (1.0 - fi) + (b[j] * (1.0 - fj) + b[j + 1] * fj) * fi)


class SlipControl:
    """Per-wheel PI slip control to the ECU tyre's optimum slip, regeneration first (module notes)."""

    Options = SlipControlOptions
    INPUTS = (Input("kappa", "-", "ISO slip of each wheel (+ driving, - braking)", per_wheel=True),
              Input("vx", "m/s", "vehicle speed estimate for the gain schedule", optional=True),
              Input("mu", "-", "road friction estimate (target = friction, and the prior)", per_wheel=True,
                    optional=True))
    SIGNALS = (Signal("target_slip", "-", "lambda*: |slip| target in the demand's direction", per_wheel=True),
               Signal("slip_error", "-", "lambda* - lambda (0 without a demand)", per_wheel=True),
               Signal("torque_command", "N m", "controlled total wheel torque s Q after coordination",
                      per_wheel=True),
               Signal("regen_share", "-", "regenerative share of the braking torque commanded", per_wheel=True),
               Signal("yaw_scale", "-", "coordination factor k", per_wheel=True),
               Signal("friction", "-", "road friction the target uses", per_wheel=True),
               Signal("active", "-", "1 while the wheel is limited", per_wheel=True))
    ACCEPTS = (ActuatorCommand, DriverDemand)     # a DriverDemand: the pass-through's command
    PRODUCES = ActuatorCommand

    def __init__(self, options: SlipControlOptions = SlipControlOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        self._as_command = CommandFromDriver(ctx)
        cal, o = ctx.calibration, self.options
        self._ctx, self._period = ctx, ctx.period
        self._wheel = w = NominalWheel.from_calibration(cal)
        self._gain, self._radius = w.brake_gain.tolist(), w.radius.tolist()
        self._motor = MotorModel.from_calibration(cal)
        self._planar = PlanarParams.from_calibration(cal)
        self._max_pressure = float(cal.vehicle.brake.max_pressure)
        self._brake = BrakeLagModel(cal, ctx.period)     # p_hat: the pressures the commands sent give
        self._mu_a = 1.0 - lag_factor(o.friction_time_constant, ctx.period)
        self._force_a = 1.0 - lag_factor(o.force_time_constant, ctx.period)
        mf = MagicFormula.from_params(cal.tyre.params)
        self._fnomin = float(cal.tyre.params["FNOMIN"])
        self._peak_per_mu = mf.peak_force(_LOAD_GRID * self._fnomin, 1.0).tolist()   # D_x1 [N]
        self._tables = {s: optimum_slip_table(mf, self._fnomin, s).tolist() for s in (-1.0, 1.0)}
        self._wheel_y = cal.wheel_xy[:, 1].tolist()
        self._integral, self._sign = [0.0] * 4, [0.0] * 4
        self._active = [False] * 4
        self._mu_filtered = [math.nan] * 4     # low-passed utilisation [-]
        self._force = [math.nan] * 4           # low-passed tyre force F_d [N]
        self._mu_target = [1.0] * 4            # the friction the target uses [-]
        self._targets = [math.inf] * 4         # the previous update's targets [-]

    # ---- pieces of one update ----------------------------------------------------------------
    def _pressures(self, sensors) -> list:
        """The wheel pressures [bar] the friction torque is taken from (model or sensor)."""
        expected = self._brake.advance()
        if self.options.friction_estimate == "sensor":
            return [max(p, 0.0) for p in sensors.brake_pressure.tolist()]
        return expected

    def _friction(self, i: int, used: float, prior: float, beyond: bool) -> float:
        """The road friction [-] wheel i's target uses (module notes), from its utilisation
        ``used`` [-]; ``beyond``: its slip is past its target (the tyre at or past its peak)."""
        f = self._mu_filtered[i]
        f = used if not math.isfinite(f) else f + self._mu_a * (used - f)
        self._mu_filtered[i] = f
        if self.options.target == "friction":
            mu = prior
        elif self._active[i]:       # limited: from the prior (or what it had) towards the utilisation
            m = self._mu_target[i]
            relaxed = m + self._mu_a * (used - m)
            mu = relaxed if beyond else max(m, relaxed)     # a wheel short of its target only learns up
        else:
            mu = max(f, prior)
        self._mu_target[i] = mu
        return mu

    def _target(self, i: int, sign: float, load: float, mu: float) -> float:
        """lambda* [-] of wheel i in the direction ``sign`` at load [N] and friction mu."""
        o = self.options
        if o.target == "fixed":
            return o.target_slip
        return o.target_scale * table_lookup(self._tables[-1.0 if sign < 0.0 else 1.0], load / self._fnomin, mu)

    def _pi(self, i: int, sign: float, q_dem: float, lam: float, target: float, speed: float,
            q_applied: float, q_ff: float) -> float:
        """One wheel's law (module notes): the controlled torque magnitude Q [N m] from the
        feed-forward ``q_ff`` (the torque the tyre's force takes, r |F_d|) and the PI on the slip."""
        o = self.options
        slow = speed < o.min_speed and sign < 0.0          # braking at walking pace: hand over
        if sign != self._sign[i] or sign == 0.0 or slow or not math.isfinite(lam):
            self._sign[i], self._active[i] = sign, False
            return q_dem
        e = target - lam
        if not self._active[i]:
            if e >= 0.0:
                return q_dem
            self._active[i] = True
            self._integral[i] = min(max(q_applied, 0.0), q_dem) - q_ff     # bumpless
        kp = o.bandwidth * self._wheel.inertia * speed / self._radius[i]
        u = q_ff + self._integral[i] + kp * e
        integral = self._integral[i] + o.integral_corner * kp * e * self._period
        self._integral[i] = min(max(integral, -q_ff), q_dem - q_ff)          # anti-windup
        if u >= q_dem:
            self._active[i] = False
            return q_dem
        return max(u, 0.0)

    # ---- update ---------------------------------------------------------------------------------
    def update(self, t, sensors, inputs, upstream: ActuatorCommand, demand):
        upstream = self._as_command(upstream)
        o, w = self.options, self._wheel
        gain, radius = self._gain, self._radius
        p_up = [max(p, 0.0) for p in upstream.brake_pressure.tolist()]
        t_dem = [m - g * p for m, g, p in zip(upstream.torque.tolist(), gain, p_up)]
        pressure = self._pressures(sensors)
        motor_meas = sensors.motor_torque.tolist()
        applied = [m - g * p for m, g, p in zip(motor_meas, gain, pressure)]
        ax = longitudinal_acceleration(sensors.ax, self._planar.pitch_gradient)
        loads = wheel_loads(ax, sensors.ay, self._planar).tolist()
        forces = friction_force(applied, sensors.wheel_accel, w.inertia, w.radius).tolist()
        prior = self._ctx.calibration.friction(inputs.get("mu")).tolist()
        kappa, omega = inputs["kappa"].tolist(), sensors.wheel_speed.tolist()
        vx = inputs.get("vx")
        targets, errors, mus, limited = [0.0] * 4, [0.0] * 4, [0.0] * 4, [0.0] * 4
        last = self._targets
        for i in range(4):
            load = max(loads[i], 0.05 * self._fnomin)
            f = self._force[i]
            self._force[i] = f = forces[i] if not math.isfinite(f) else f + self._force_a * (forces[i] - f)
            used = abs(f) / _interp(load / self._fnomin, self._peak_per_mu)
            s = 1.0 if t_dem[i] > 0.0 else (-1.0 if t_dem[i] < 0.0 else 0.0)
            lam = s * kappa[i]
            beyond = lam > last[i]
            mus[i] = mu = self._friction(i, used if math.isfinite(used) else 0.0, prior[i], beyond)
            k = max(kappa[i], -0.5) if math.isfinite(kappa[i]) else 0.0
            speed = vx if vx is not None and math.isfinite(vx) else radius[i] * omega[i] / (1.0 + k)
            target = self._target(i, s, load, mu)
            if s > 0.0:             # driving: the slip-speed floor (module notes)
                target = max(target, o.min_slip_speed / max(abs(speed), 1e-3))
            targets[i] = target
            q_ff = max(s * f * radius[i], 0.0)
            limited[i] = s * self._pi(i, s, abs(t_dem[i]), lam, target, abs(speed), s * applied[i], q_ff)
            errors[i] = target - lam if s != 0.0 and math.isfinite(lam) else 0.0
        self._targets = targets
        scale = yaw_moment_scale(t_dem, limited, self._wheel_y, radius, o.yaw_moment_limit)
        total = [k * q for k, q in zip(scale.tolist(), limited)]
        motor, share = self._split(t_dem, total, omega, pressure, p_up)
        out = ActuatorCommand(torque=np.array(motor), brake_pressure=np.array(self._brake.command),
                              steer_front=upstream.steer_front, steer_rear=upstream.steer_rear)
        return out, {"target_slip": np.array(targets), "slip_error": np.array(errors),
                     "torque_command": np.array(total), "regen_share": np.array(share), "yaw_scale": scale,
                     "friction": np.array(mus), "active": np.array(self._active, float)}

    def _split(self, t_dem: list, total: list, omega: list, pressure: list, p_up: list):
        """Motor torques and regenerative shares (4,) for the wheel totals [N m]; sets the
        pressure commands (module notes: regeneration first, the friction brake for the rest)."""
        o, gain = self.options, self._gain
        motor, share, p_cmd = [0.0] * 4, [0.0] * 4, [0.0] * 4
        for i in range(4):
            if t_dem[i] >= 0.0:                  # driving (or nothing): the motor, upstream pressure
                p_cmd[i] = p_up[i]
                motor[i] = torque_envelope(total[i] + gain[i] * p_up[i], omega[i], self._motor)
                continue
            q = -total[i]
            regen = -torque_envelope(-1e12, omega[i], self._motor)
            keep = regen * (1.0 - o.regen_reserve) if self._active[i] else regen
            p_cmd[i] = min(max(q - keep, 0.0) / gain[i], self._max_pressure)
            motor[i] = -min(max(q - gain[i] * pressure[i], 0.0), regen)
            share[i] = -motor[i] / q if q > 0.0 else 0.0
        self._brake.command = p_cmd
        return motor, share


def _interp(x: float, table: list) -> float:
    """Linear interpolation of a table over _LOAD_GRID at relative load ``x``, clamped."""
    i, f = _cell(x, _LOAD0, _DLOAD, len(_LOAD_GRID))
    return table[i] * (1.0 - f) + table[i + 1] * f
