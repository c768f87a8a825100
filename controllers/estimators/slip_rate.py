"""Slip Ratio Estimation without a vehicle-speed sensor: seed 002 section 2.5.2, eq 2.16 (Fujii &
Fujimoto 2007), with a re-anchoring in adhesion against its known offset. Per wheel (fl fr rl
rr), SI units; measured: wheel speeds, motor torques, brake pressures; nothing else.

Model (the quarter vehicle of :mod:`controllers.common.wheel_dynamics`)::

    J omega_dot = T - r F_d,     M V_dot = F_d                                       (1)

T the wheel torque (measured motor torque minus brake gain x measured pressure,
``wheel_torque``), M the wheel's share of the calibrated mass (``equivalent_mass``), J and r
from the calibration (``NominalWheel``). Driving, lambda = (r omega - V) / (r omega) (eq 2.15
with r omega > V); differentiating and eliminating V_dot and F_d with (1) gives eq 2.16, which
the seed prints garbled (its fraction bars are lost); reconstructed here::

    lambda_dot = -(omega_dot / omega) lambda + (1 + J / (r^2 M)) omega_dot / omega
                 - T / (r^2 M omega)                                                 (eq 2.16)

Exact discretisation. lambda = 1 - V / (r omega) is a change of variable, so eq 2.16 is
integrated exactly by integrating the wheel's implied ground speed V_i (the state) and mapping
it through eq 2.15 (the output). (1) gives J d omega = T dt - r F_d dt = T dt - r M dV, so
over one period, with T by the trapezoid of its samples::

    V_k = V_{k-1} + (T dt - J (omega_k - omega_{k-1})) / (r M)                       (2)
    lambda_k = (r omega_k - V_k) / max(|r omega_k|, |V_k|, epsilon)                  (eq 2.15)

No vehicle-speed sensor is used and no wheel speed is differentiated: summed over n steps the
J d omega terms telescope to J (omega_n - omega_0), so an encoder's error e_k on omega enters
V only as J (e_n - e_0) / (r M) (at most J q / (r M) for a quantum q: 0.004 m/s for seed000_ev
with 16384 counts at 1 kHz, q = 0.38 rad/s), never accumulated. An Euler step of eq 2.16
itself divides the differenced, quantised omega by omega and drifts (tests/test_slip_rate.py).
(2) holds for braking (V > r omega) unchanged: one state for both directions, where eq 2.16 is
only the driving branch of eq 2.15. A friction brake stops a wheel's ground speed at zero but
never reverses it (V held at 0 when the brake term alone would cross zero: a held car).
Start: V = r omega at the first update (the wheel assumed adhering; 0 at a standstill, where
eq 2.15's epsilon keeps the slip finite).

The known offset. The model's errors (drag, rolling resistance, grade, the mass share) leave
an error delta_V in V that (2) never corrects; its slip error delta_lambda = -delta_V / (r omega)
follows e_dot = -(omega_dot / omega) e (the homogeneous part of eq 2.16): it grows as omega
falls, the "offset due to the error not converging for omega_dot < 0" after re-adhesion
(measured in tests/test_validate_slip_rate.py: 0.003 while spinning up, 0.04 after re-adhesion,
0.11 as the wheel then brakes to half its speed).

On a full car the mass each wheel carries is not given. A rigid car accelerates as one body,
so with M_i = m F_i / sum_j F_j (``mass_share = "force"``, default) every wheel's (2) is the
same step, the car's: the sum of the four spin balances, less the tyres' rolling resistance
QSY1 F_z,i (the spin balance's force includes it: 15 % of a spinning wheel's force on ice,
which Yin et al. and the plain eq 2.16 leave in), over the calibrated mass, with each wheel
apart from the CG by the yaw kinematics (gyro yaw rate r_z, wheel at y_i)::

    V_i,k = V_i,k-1 + (sum_j (T_j dt - J d omega_j) / r_j - sum_j F_rr,j dt) / m - y_i d r_z    (2')

Measured on seed000_ev launching on ice under slip control: with the torque share (2) the
rear wheels' V ran 80 % fast after 18 s (17.3 m/s against 9.5), so the controller held a
slip of 0.85 it took for 0.01; with (2') the wheels' V follows the car's.

Remedies. The first, adopted by default, is the model (2'): the offset is the integration's
model error, and the rigid car's mass share with the rolling resistance leaves little of it
(the full-car re-adhesion of tests/test_validate_slip_rate.py: mean |error| 0.005 against
0.04 for the seed's eq 2.16). The second, an option (``re_anchor``, default off, measured in
the tests), re-anchors V in adhesion; it fails where a slip controller needs it most: a wheel
held at a steady slip on ice accelerates with the car, passes the adhesion test (3) below,
and is pulled to "adhering" (measured in a launch on ice under slip control: V 60 % fast
after 4 s, and the controller then lets the wheels spin at a slip of 0.75). Adhesion is seen from the
wheels' own dynamics: a wheel adheres when its rim accelerates with the car, the car's
acceleration being the sum of the four tyre forces of eq 2.18 (``friction_force``, from T and
omega_dot = d omega / dt) over the calibrated mass::

    res_i = LP(r_i omega_dot_i - sum_j F_j / m),   |res_i| <= a_tol + rel_tol |a|,   a = LP(sum_j F_j) / m   (3)

held for ``hold_time``; LP: two cascaded first-order low-passes of ``detect_time_constant``, the
first clipped at ``CLIP`` x the tolerance (a re-adhesion's transient, metres per second of rim
speed lost in a tenth of a second, is then forgotten in about 3 time constants instead of 9).
For four equal torques (3) is the per-wheel test LP((J + r^2 M) omega_dot) = LP(T) (the wheel
accelerates as if it carried its share of the car); unlike that test, (3) also holds for an
undriven wheel (M floored, F not its torque share). While a wheel adheres, V is pulled toward
the rim speed at the tyre's linear-range slip, with a time constant ``anchor_time_constant``::

    V* = r omega / (1 + sign(omega) kappa_lin),  kappa_lin = LP(F_i) / C_kappa_i          (4)

(the same as r omega (1 - lambda_lin) with lambda_lin = kappa_lin / (1 + kappa_lin), eq 2.15;
C_kappa the calibrated slip stiffness at the static load). A plausibility gate keeps (4) to
corrections the model error can explain: a bound U_i on |delta_V| grows at a_tol + rel_tol |a|
while not anchoring (what (3) accepts as model error is what (2) may accumulate), shrinks with
the anchoring, and (4) acts only while |V* - V| <= U_i + ``anchor_margin`` and the estimated
|lambda| <= ``anchor_slip_limit``. They refuse the false adhesion of a wheel spinning at a
constant speed (a power limit), locked, or held at a slip lambda on ice, which (3) cannot tell
from adhesion when lambda |a| < a_tol (a locked rear wheel of seed000_ev braking at 0.04 g on
ice passes (3)); a wheel held at a moderate slip on ice for seconds still passes both. Limits: the pull is
proportional, so in adhesion V lags V* by the model's drift x anchor_time_constant (0.25 m/s^2
of payload and rolling resistance: 0.05 m/s, a slip error of 0.005 at 10 m/s); on a full car
the mass share m |T_i| / sum |T_j| is not the axle's force share, so with equal torques the
front V_i runs fast and the rear slow while the wheels spin (seed000_ev on ice: +35 %, -8 %
against vx after 3 s; 0.005 in eq 2.15 slip at 98 % slip, 20-30 % in the ISO kappa).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.wheel import SLIP_EPSILON, slip_ratio
from controllers.common.wheel_dynamics import NominalWheel, equivalent_mass, friction_force, wheel_torque
from vehsim.ecu_api import PluginContext, RateOptions, Signal, param

CLIP = 4.0   # the residual's first low-pass stage is clipped at CLIP x the tolerance of (3)


@dataclass(frozen=True, kw_only=True)
class SlipRateOptions(RateOptions):
    # 1 kHz: the integration (2) wants the torque and wheel-speed samples at the drives' rate.
    rate_hz: float = param(1000.0, unit="Hz", lo=0.1, hi=10000.0,
                           doc="update rate; its period must be a whole number of physics steps")
    # eq 2.15's epsilon as the other slip estimators use it (a stopped wheel on a stopped car).
    epsilon: float = param(SLIP_EPSILON, unit="m/s", lo=1e-4, hi=10.0,
                           doc="smallest denominator of eq 2.15 and of kappa")
    # off: with (2') the model error that makes the offset is small (0.005 after re-adhesion on
    # the full car against 0.04 with the torque share), and (3) takes a wheel spinning at a
    # steady slip on ice for adhering (module notes): the anchoring then ruins the estimate.
    re_anchor: bool = param(False, doc="pull V toward the linear-range rim speed while a wheel adheres "
                                       "(false: the integration (2) / (2') alone)")
    # 0.1 s: a 16384-count encoder at 1 kHz quantises omega by 0.38 rad/s; through two 0.1 s
    # stages the rim acceleration's error stays below 0.22 m/s^2 (below a_tol), 0.05 s: 0.44.
    detect_time_constant: float = param(0.1, unit="s", lo=1e-3, hi=2.0,
                                        doc="each of the two low-pass stages of the adhesion test (3)")
    # 0.3 m/s^2: above the filtered encoder noise (0.22) and rolling resistance (about 0.12).
    accel_tolerance: float = param(0.3, unit="m/s^2", lo=0.0, hi=20.0,
                                   doc="a_tol of (3); also the bound's growth rate")
    # 0.2: the payload's share of the mass (+-20 %) a calibrated ECU does not know.
    relative_tolerance: float = param(0.2, unit="-", lo=0.0, hi=1.0,
                                      doc="rel_tol of (3): per unit of the car's acceleration")
    # 0.1 s: one filter time constant; shorter admits the zero-crossing of res at re-adhesion.
    hold_time: float = param(0.1, unit="s", lo=0.0, hi=10.0,
                             doc="(3) must hold this long before a wheel counts as adhering")
    # 0.2 s: averages the encoder's 0.12 m/s rim-speed quantum to mm/s, yet removes an offset
    # in about half a second (a slip controller's reference moves slower).
    anchor_time_constant: float = param(0.2, unit="s", lo=1e-3, hi=100.0,
                                        doc="time constant of the pull (4) toward the rim speed")
    # 0.2 m/s: above the rim-speed quantum (0.12 m/s) of a 16384-count encoder at 1 kHz.
    anchor_margin: float = param(0.2, unit="m/s", lo=0.0, hi=10.0,
                                 doc="(4) acts while |V* - V| <= the error bound + this")
    # 0.5: beyond half of eq 2.15's range a wheel is locking or spinning; the offsets (4) is
    # for are a few hundredths to tenths (a locked wheel on ice passes (3): 0.4 m/s^2 braking).
    anchor_slip_limit: float = param(0.5, unit="-", lo=0.0, hi=1.0,
                                     doc="(4) acts only while the estimated |slip| (eq 2.15) <= this")
    # "force": M_i = m F_i / sum F_j, the mass share a rigid car gives each wheel (module notes,
    # (2')); "torque": m |T_i| / sum |T_j| (equal torques: m / 4), which on a full car lets the
    # front wheels' V run 35 % fast and the rear ones' slow while they spin.
    mass_share: str = param("force", choices=("force", "torque"),
                            doc="the mass M_i each wheel's eq 2.16 carries")


class SlipRateEstimator:
    """Seed 002 eq 2.16 Slip Ratio Estimation per wheel: eq 2.16 integrated exactly as the
    wheel's implied ground speed (2), with an optional re-anchoring in adhesion (3)-(4)."""

    Options = SlipRateOptions
    INPUTS = ()
    OUTPUTS = (Signal("slip", "-", "seed 002 eq 2.15 slip of the eq 2.16 estimate, in [-1, 1]", per_wheel=True),
               Signal("kappa", "-", "ISO slip (r omega - V) / max(|V|, epsilon)", per_wheel=True),
               Signal("ground_speed", "m/s", "V_i: the wheel's implied ground speed (eq 2.16's state)",
                      per_wheel=True))
    SIGNALS = (Signal("adhesion", "-", "1 while the adhesion test (3) has held for hold_time (0: re_anchor off)",
                      per_wheel=True),)

    def __init__(self, options: SlipRateOptions = SlipRateOptions()):
        self.options, self.rate_hz = options, options.rate_hz
        self._v: list[float] | None = None

    def reset(self, ctx: PluginContext) -> None:
        o = self.options
        self._wheel = NominalWheel.from_calibration(ctx.calibration)
        self._r = self._wheel.radius.tolist()
        self._gain = self._wheel.brake_gain.tolist()
        self._stiffness = np.asarray(ctx.calibration.tyre.slip_stiffness, float).tolist()
        self._dt = dt = float(ctx.period)
        self._k_detect = 1.0 - math.exp(-dt / o.detect_time_constant)
        self._k_anchor = 1.0 - math.exp(-dt / o.anchor_time_constant)
        self._hold_ticks = math.ceil(o.hold_time / dt - 1e-9)
        self._v = None
        cal = ctx.calibration
        qsy1 = float(cal.tyre.params.get("QSY1", 0.0))
        self._rolling = (qsy1 * cal.vehicle.static_wheel_loads).tolist()    # F_rr,i = QSY1 Fz,i [N]
        self._y = cal.wheel_xy[:, 1].tolist()
        self._yaw_rate = 0.0

    def _start(self, w: list[float], torque: list[float], mass: list[float]) -> None:
        """The first update: every wheel adhering (V = r omega, the tyre force of a wheel that
        carries its share: F = T r M / (J + r^2 M), a residual of 0)."""
        J, r = self._wheel.inertia, self._r
        self._v = [r[i] * w[i] for i in range(4)]
        self._w, self._torque = list(w), list(torque)
        self._yaw_rate = 0.0
        force = [torque[i] * r[i] * mass[i] / (J + r[i] ** 2 * mass[i]) for i in range(4)]
        self._lp = [force, list(force), [0.0] * 4, [0.0] * 4]   # F stage 1, 2; residual stage 1, 2
        self._held = [self._hold_ticks] * 4
        self._bound = [0.0] * 4

    def update(self, t, sensors, inputs, last_command):
        o, nw = self.options, self._wheel
        w_arr = sensors.wheel_speed
        t_arr = wheel_torque(sensors.motor_torque, sensors.brake_pressure, w_arr, nw.brake_gain)
        w, torque = w_arr.tolist(), t_arr.tolist()
        mass = equivalent_mass(t_arr, nw.mass).tolist()
        adhesion = [0.0] * 4
        if self._v is None:
            self._start(w, torque, mass)
        else:
            accel = self._integrate(w, torque, mass, sensors.motor_torque.tolist(),
                                    sensors.brake_pressure.tolist(), float(sensors.gyro[2]))
            if o.re_anchor:
                adhesion = self._anchor(w, accel, friction_force(t_arr, accel, nw.inertia, nw.radius).tolist())
        v, r, eps = self._v, self._r, o.epsilon
        kappa = [(r[i] * w[i] - v[i]) / max(abs(v[i]), eps) for i in range(4)]
        return {"slip": slip_ratio(w_arr, nw.radius, v, eps), "kappa": kappa, "ground_speed": list(v),
                "adhesion": adhesion}

    def _integrate(self, w, torque, mass, motor, pressure, yaw_rate: float) -> list[float]:
        """One step of (2) per wheel, or of (2') with ``mass_share`` = "force"; the wheel
        accelerations d omega / dt [rad/s^2]."""
        v, wp, tp = self._v, self._w, self._torque
        J, r, gain, dt = self._wheel.inertia, self._r, self._gain, self._dt
        impulse = [(0.5 * (torque[i] + tp[i]) * dt - J * (w[i] - wp[i])) / r[i] for i in range(4)]
        if self.options.mass_share == "force":      # (2'): the car's speed change, and the yaw kinematics
            rolling = sum(f if wi >= 0.0 else -f for f, wi in zip(self._rolling, w)) * dt
            dv_car = (sum(impulse) - rolling) / self._wheel.mass
            dyaw = yaw_rate - self._yaw_rate
            dv = [dv_car - y * dyaw for y in self._y]
        else:
            dv = [impulse[i] / mass[i] for i in range(4)]
        self._yaw_rate = yaw_rate
        accel = [0.0] * 4
        for i in range(4):
            dw = w[i] - wp[i]
            v_new = v[i] + dv[i]                                                              # (2)
            if v_new * v[i] <= 0.0 and gain[i] * pressure[i] > abs(motor[i]):
                v_new = 0.0                  # a friction brake stops the ground speed, never reverses it
            v[i] = v_new
            accel[i] = dw / dt
        self._w, self._torque = w, torque
        return accel

    def _anchor(self, w: list[float], accel: list[float], force: list[float]) -> list[float]:
        """The adhesion test (3) with its hold, the bound and the pull (4); 1.0 where adhering.

        The residual's first low-pass stage is clipped at ``CLIP`` x the tolerance: the test
        only needs to know that a transient (a re-adhesion: the rim speed falling metres per
        second in a tenth of a second) is large, and forgets it in about 3 time constants
        instead of the 9 its full size would take, while the encoder noise stays unclipped."""
        o, v, r, k, kd = self.options, self._v, self._r, self._k_anchor, self._k_detect
        f1, f2, g1, g2 = self._lp
        held, bound, stiffness, hold = self._held, self._bound, self._stiffness, self._hold_ticks
        margin, limit, eps = o.anchor_margin, o.anchor_slip_limit, o.epsilon
        m = self._wheel.mass
        a_raw = sum(force) / m
        for i in range(4):
            f1[i] += kd * (force[i] - f1[i])
            f2[i] += kd * (f1[i] - f2[i])
        a = sum(f2) / m
        tol = o.accel_tolerance + o.relative_tolerance * abs(a)
        clip, grow = CLIP * tol, tol * self._dt
        adhesion = [0.0] * 4
        for i in range(4):
            g = g1[i] + kd * (r[i] * accel[i] - a_raw - g1[i])
            g1[i] = g = clip if g > clip else (-clip if g < -clip else g)
            g2[i] = g = g2[i] + kd * (g - g2[i])
            if -tol <= g <= tol:
                if held[i] < hold:
                    held[i] += 1
                else:
                    adhesion[i] = 1.0
                    kappa_lin = min(max(f2[i] / stiffness[i], -0.5), 0.5)
                    rim = r[i] * w[i]
                    target = rim / (1.0 + (kappa_lin if w[i] >= 0.0 else -kappa_lin))          # (4)
                    if (abs(target - v[i]) <= bound[i] + margin
                            and abs(rim - v[i]) <= limit * max(abs(rim), abs(v[i]), eps)):   # eq 2.15
                        v[i] += k * (target - v[i])
                        bound[i] *= 1.0 - k
                        continue
            else:
                held[i] = 0
            bound[i] += grow
        return adhesion
