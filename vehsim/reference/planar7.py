"""The 7-DOF planar vehicle model of seed 000 (eqs 1-5, 9), integrated with scipy's solve_ivp.

Written from the seed's equations, independently of the MuJoCo plant; the only shared code is
the tyre kernel (Magic Formula ``steady_state`` and ``effective_rolling_radius`` of
:mod:`vehsim.tyre.magic_formula`), so differences against the plant come from body and
suspension dynamics, not from tyres.

States (body frame: x forward, y left; wheel order fl fr rl rr)::

    vx, vy [m/s], r [rad/s]                      eqs 1-3 (in the form m (vx' - vy r) = sum Fx ...)
    omega_i [rad/s]                              eq 4: Iw omega' = Td - Tb - Rl Fx + My
    Td_i [N m]                                   eq 9: first-order motor lag, tau Td' = T* - Td
    p_i [bar]                                    brake-pressure lag, tau_b p' = p_cmd - p

Forces: each wheel's contact velocity (vx - r y_i, vy + r x_i) rotated into the wheel frame
by its steer angle; kappa = (omega Re - Vx) / Vx (|Vx| floored at VXLOW / 10, as the tyre
convention), alpha = atan(Vy / |Vx|); the Magic Formula gives Fx, Fy, Mz, My at the
quasi-static load of eq 5. Seed 000's eqs 1-3 are completed with the tyres' aligning
moments Mz (the tyre file has pneumatic trail; the plant's tyres apply it), aerodynamic
drag 0.5 rho CdA V^2 against the velocity (seed 002 eq 3.19), rolling resistance from the
tyre's My on the wheel spin (in place of seed 002's Krr m g, eq 3.20), the in-wheel motors'
torque-speed envelope (constant torque, then constant power) and the brake as a torque
opposing the spin.

Load transfer (eq 5), with ax = sum Fx / m, ay = sum Fy / m (drag included) solved by
fixed-point iteration at every right-hand-side evaluation (the loop is algebraic). Eq 5's pitch
and roll moments m ax h, m ay h assume that every force on the car acts at the ground; they are
completed with what else acts on a rigid car rolling on four tyres (eq 5 is the case with all
of these zero)::

    Fz_fl,fr = m g lr / 2l - P / 2l -/+ s R / Bf,     Fz_rl,rr = m g lf / 2l + P / 2l -/+ (1 - s) R / Br

    P = m ax h - Dx (h + h_a) - sum My_i + sum dHy_i/dt                      (pitch, about the CG)
    R = [m ay h - Dy (h + h_a) + sum Mx_i - sum dHx_i/dt] / (1 - m g h / K)  (roll, about the CG)

* Dx, Dy: the aerodynamic drag (body-frame components) acts on its line h_a above the CG
  (vehicle ``aero.centre_height``), not at the ground: its moment about the CG is D h_a, while
  eq 5's m ax h (ax includes the drag) gives it the ground's lever -h. Without the correction
  the 7-DOF moves Dx h / l of load onto the front axle (seed000_ev at 100 km/h: 57 N).
* My, Mx: the tyres' rolling-resistance and overturning moments (pure moments on the car).
* dH_i/dt: the spin angular momentum of each wheel, H_i = Iw omega_i a_i along its axle
  a_i = (-sin delta_i, cos delta_i, 0) (body frame), turning with the car and its steer,
  psi_i' = r + delta_i'::

      dHx_i/dt = -Iw (omega_i' sin delta_i + omega_i psi_i' cos delta_i)   (gyroscopic roll moment)
      dHy_i/dt =  Iw (omega_i' cos delta_i - omega_i psi_i' sin delta_i)   (spin acceleration)

  with omega_i' of eq 4 (Iw omega' = Td - Tb - Rl Fx + My). Cornering, r Iw sum omega moves
  load to the outer wheels as the lateral force does (step steer at 100 km/h, ay 3.7 m/s^2:
  55 N m, 1.9 % of m ay h); accelerating or braking, Iw sum omega' adds to m ax h.
* 1 / (1 - m g h / K): the car rolls on its compliant tyres (and springs) by phi = R / K, K the
  total roll stiffness about the ground (``roll_stiffness``), and its CG then lies h phi
  outboard of the contact patches: gravity adds m g h phi to the roll moment. Exact for the
  rigid car on its tyres (the plant's stiff suspension: all the mass rolls by phi); with a
  compliant suspension too, since the plant's slide-joint wheels roll with the body. The pitch
  counterpart m g h theta is left out (about 0.4 % of P: m g h over the pitch stiffness on the
  tyres, ~3x the roll stiffness). ``roll_stiffness`` None: the rigid car of seed 000.

The lateral transfer is split front : rear = lr : lf in eq 5 (s = lr / l). ``lateral_share_front``
generalises that: the front axle takes the share s of R; a car whose roll stiffness is split
differently (the plant's stiff-suspension car stands on four tyre springs: 0.51) is matched by
its roll-stiffness distribution. What the quasi-static loads leave out is the car's roll and
pitch inertia on its tyres (Ix phi'', Iy theta'', heave): transients only. Wheel-centre tracks:
seed 000 uses one B; the VehicleSpec's front and rear tracks are used where they differ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.integrate import solve_ivp

from vehsim.jitcache import numba  # numba, with the kernel cache keyed to this source
from vehsim.tyre.magic_formula import (N_OUT, OUT_FX, OUT_FY, OUT_MX, OUT_MY, OUT_MZ, MagicFormulaTyre,
                                       effective_rolling_radius, static_deflection, steady_state)
from vehsim.vehicle import GRAVITY, VehicleSpec

N_STATE = 15
N_AUX = 30  # ax, ay, then fz, fx, fy, kappa, alpha, mz, my (4 each)

# parameter vector layout
(P_M, P_IZ, P_LF, P_LR, P_H, P_BF, P_BR, P_IW, P_KDRAG, P_TAU_M, P_TMAX, P_PMAX, P_TREGEN,
 P_PREGEN, P_TAU_B, P_GAIN_F, P_GAIN_R, P_MU_SCALE, P_USE_MODE, P_SHARE_F, P_VX_FLOOR, P_MZ_ON,
 P_R_FREE, P_W_EPS, P_H_AERO, P_ROLL_GAIN, P_SPIN_ON) = range(27)
N_PAR = 27


@dataclass(frozen=True)
class Planar7Params:
    """Vehicle data of the 7-DOF model (SI)."""

    mass: float
    yaw_inertia: float
    lf: float
    lr: float
    cg_height: float
    track_front: float
    track_rear: float
    wheel_inertia: float
    drag_k: float                  # 0.5 rho CdA [kg/m]
    motor_tau: float
    motor_max_torque: float        # per wheel, at the wheel
    motor_max_power: float         # per wheel
    regen_torque: float
    regen_power: float
    driven: tuple[float, float, float, float]
    brake_tau: float
    brake_gain_front: float        # N m/bar
    brake_gain_rear: float
    steer_ratio: float
    mu_test: float = 1.0
    lateral_share_front: float | None = None   # None: seed 000 eq 5 (lr / l)
    aligning_moment: bool = True
    aero_height: float = 0.0                   # drag line above the CG [m]
    roll_stiffness: float | None = None        # total, about the ground [N m/rad]; None: rigid
    wheel_spin_moments: bool = True            # the wheels' dH/dt in the pitch and roll moments

    @classmethod
    def from_vehicle(cls, v: VehicleSpec, **overrides) -> "Planar7Params":
        m = v.motor
        p = cls(mass=v.mass.total, yaw_inertia=v.mass.yaw_inertia, lf=v.mass.cg_to_front_axle,
                lr=v.mass.cg_to_rear_axle, cg_height=v.mass.cg_height, track_front=v.track.front,
                track_rear=v.track.rear, wheel_inertia=v.wheel.spin_inertia,
                drag_k=0.5 * v.aero.air_density * v.aero.drag_area, motor_tau=m.time_constant,
                motor_max_torque=m.max_torque * m.gear_ratio, motor_max_power=m.max_power,
                regen_torque=m.regen_torque * m.gear_ratio, regen_power=m.regen_power,
                driven=tuple(float(x) for x in m.wheel_mask), brake_tau=v.brake.time_constant,
                brake_gain_front=v.brake.gain_front, brake_gain_rear=v.brake.gain_rear,
                steer_ratio=v.steering.ratio, mu_test=v.wheel.mu_test,
                aero_height=v.aero.centre_height)
        if m.order != 1:
            raise ValueError("the 7-DOF reference models the first-order motor of seed 000 eq 9 only")
        return replace(p, **overrides)

    @property
    def wheelbase(self) -> float:
        return self.lf + self.lr


@dataclass(frozen=True)
class Planar7Inputs:
    """Driver inputs sampled on a time grid: front road-wheel angle [rad], wheel torque
    commands [N m] (n, 4), brake pressure command [bar] (n,)."""

    t: np.ndarray
    steer: np.ndarray
    torque: np.ndarray
    brake: np.ndarray

    @classmethod
    def from_functions(cls, t, steering_wheel_deg, total_torque, brake_bar, params: Planar7Params):
        """From the driver's demand functions of time (steering-wheel angle [deg], total wheel
        torque [N m] split equally over the driven wheels, brake pressure [bar]) - the inputs the
        plant's pass-through controller makes of the same demand."""
        t = np.asarray(t, dtype=float)
        swa = np.array([steering_wheel_deg(x) for x in t])
        tq = np.array([total_torque(x) for x in t])
        br = np.array([max(brake_bar(x), 0.0) for x in t])
        share = np.asarray(params.driven) / max(sum(params.driven), 1.0)
        return cls(t, np.radians(swa) / params.steer_ratio, tq[:, None] * share[None, :], br)


@numba.njit(cache=True)
def _lin(t, ts, xs):
    return np.interp(t, ts, xs)


@numba.njit(cache=True)
def _envelope(cmd, omega, tmax, pmax, tregen, pregen):
    w = abs(omega)
    if cmd * omega >= 0.0:
        lim = tmax
        if w * lim > pmax:
            lim = pmax / w
    else:
        lim = tregen
        if w * lim > pregen:
            lim = pregen / w
    return min(max(cmd, -lim), lim)


@numba.njit(cache=True)
def _spin_accel(y, i, par, fz, fx, my, pcmd, fz_tab, rho_tab):
    """Eq 4: omega_i' = (Td - Tb - Rl Fx + My) / Iw, Rl the loaded radius at Fz."""
    w = y[3 + i]
    rl = par[P_R_FREE] - np.interp(max(fz, 0.0), fz_tab, rho_tab)
    gain = par[P_GAIN_F] if i < 2 else par[P_GAIN_R]
    sat = min(max(w / par[P_W_EPS], -1.0), 1.0)
    tb = gain * max(y[11 + i], 0.0) * sat
    return (y[7 + i] - tb - rl * fx + my) / par[P_IW]


@numba.njit(cache=True)
def _evaluate(t, y, par, driven, mirror, tyre_p, fz_tab, rho_tab, ts, steer_in, steer_rate_in, torque_in,
              brake_in, guess, dy, aux, out):
    """State derivative ``dy`` and auxiliary outputs ``aux`` at (t, y)."""
    m, iz, lf, lr, h = par[P_M], par[P_IZ], par[P_LF], par[P_LR], par[P_H]
    bf, br = par[P_BF], par[P_BR]
    l = lf + lr
    vx, vy, r = y[0], y[1], y[2]
    delta = _lin(t, ts, steer_in)
    xs = (lf, lf, -lr, -lr)
    ys = (0.5 * bf, -0.5 * bf, 0.5 * br, -0.5 * br)
    mus = par[P_MU_SCALE]
    use_mode = int(par[P_USE_MODE])
    share_f = par[P_SHARE_F]
    floor = par[P_VX_FLOOR]
    ax, ay = guess[0], guess[1]
    fz = np.zeros(4)
    fx = np.zeros(4)
    fy = np.zeros(4)
    mz = np.zeros(4)
    my = np.zeros(4)
    mx = np.zeros(4)
    kap = np.zeros(4)
    alp = np.zeros(4)
    wdot = np.zeros(4)
    fx_b = 0.0
    fy_b = 0.0
    m_z = 0.0
    speed = math.sqrt(vx * vx + vy * vy)
    # aerodynamic drag against the velocity, on its line h_a above the CG
    drag_x = -par[P_KDRAG] * speed * vx
    drag_y = -par[P_KDRAG] * speed * vy
    h_aero = par[P_H_AERO]
    iw = par[P_IW]
    spin_on = par[P_SPIN_ON]
    ddelta = _lin(t, ts, steer_rate_in)
    pcmd = max(_lin(t, ts, brake_in), 0.0)
    p_prev = 0.0
    r_prev = 0.0
    for it in range(60):
        # eq 5 completed (module docstring): pitch P and roll R moments about the CG
        dhx = 0.0
        dhy = 0.0
        for i in range(4):
            d = delta if i < 2 else 0.0
            psi = r + (ddelta if i < 2 else 0.0)
            sd, cd = math.sin(d), math.cos(d)
            dhx -= iw * (wdot[i] * sd + y[3 + i] * psi * cd)
            dhy += iw * (wdot[i] * cd - y[3 + i] * psi * sd)
        pitch_m = (m * ax * h - drag_x * (h + h_aero) - (my[0] + my[1] + my[2] + my[3])
                   + spin_on * dhy)
        roll_m = (m * ay * h - drag_y * (h + h_aero) + (mx[0] + mx[1] + mx[2] + mx[3])
                  - spin_on * dhx) * par[P_ROLL_GAIN]
        dlong = pitch_m / (2.0 * l)
        dlat_f = share_f * roll_m / bf
        dlat_r = (1.0 - share_f) * roll_m / br
        fz[0] = m * GRAVITY * lr / (2.0 * l) - dlong - dlat_f
        fz[1] = m * GRAVITY * lr / (2.0 * l) - dlong + dlat_f
        fz[2] = m * GRAVITY * lf / (2.0 * l) + dlong - dlat_r
        fz[3] = m * GRAVITY * lf / (2.0 * l) + dlong + dlat_r
        fx_b = drag_x
        fy_b = drag_y
        m_z = 0.0
        for i in range(4):
            d = delta if i < 2 else 0.0
            c, s = math.cos(d), math.sin(d)
            vxi = vx - r * ys[i]
            vyi = vy + r * xs[i]
            vxw = c * vxi + s * vyi
            vyw = -s * vxi + c * vyi
            w = y[3 + i]
            f = max(fz[i], 0.0)
            re = effective_rolling_radius(tyre_p, f, w, 0.0)
            den = vxw if abs(vxw) >= floor else math.copysign(floor, vxw)
            kap[i] = (w * re - vxw) / den
            alp[i] = math.atan2(vyw, abs(vxw))
            if f > 0.0:
                side = mirror[i]
                steady_state(tyre_p, f, kap[i], side * alp[i], 0.0, 0.0, vxw, 0.0, w, mus, mus,
                             use_mode, out)
                fx[i] = out[OUT_FX]
                fy[i] = side * out[OUT_FY]
                mz[i] = side * out[OUT_MZ] * par[P_MZ_ON]
                my[i] = out[OUT_MY]
                mx[i] = side * out[OUT_MX] * par[P_MZ_ON]
            else:
                fx[i] = fy[i] = mz[i] = my[i] = mx[i] = 0.0
            wdot[i] = _spin_accel(y, i, par, fz[i], fx[i], my[i], pcmd, fz_tab, rho_tab)
            fxb = c * fx[i] - s * fy[i]
            fyb = s * fx[i] + c * fy[i]
            fx_b += fxb
            fy_b += fyb
            m_z += xs[i] * fyb - ys[i] * fxb + mz[i]
        ax_new, ay_new = fx_b / m, fy_b / m
        scale = m * GRAVITY * h
        done = (abs(ax_new - ax) < 1e-9 * (1.0 + abs(ax)) and abs(ay_new - ay) < 1e-9 * (1.0 + abs(ay))
                and abs(pitch_m - p_prev) < 1e-9 * scale and abs(roll_m - r_prev) < 1e-9 * scale)
        ax, ay = ax_new, ay_new
        p_prev, r_prev = pitch_m, roll_m
        if done:
            break
    guess[0], guess[1] = ax, ay
    dy[0] = ax + vy * r
    dy[1] = ay - vx * r
    dy[2] = m_z / iz
    for i in range(4):
        tm = y[7 + i]
        dy[3 + i] = _spin_accel(y, i, par, fz[i], fx[i], my[i], pcmd, fz_tab, rho_tab)
        cmd = _lin(t, ts, torque_in[:, i])
        target = _envelope(cmd, y[3 + i], par[P_TMAX], par[P_PMAX], par[P_TREGEN], par[P_PREGEN]) * driven[i]
        dy[7 + i] = (target - tm) / par[P_TAU_M]
        dy[11 + i] = (pcmd - y[11 + i]) / par[P_TAU_B]
    aux[0], aux[1] = ax, ay
    for i in range(4):
        aux[2 + i] = fz[i]
        aux[6 + i] = fx[i]
        aux[10 + i] = fy[i]
        aux[14 + i] = kap[i]
        aux[18 + i] = alp[i]
        aux[22 + i] = mz[i]
        aux[26 + i] = my[i]


STEER_RATE_WINDOW = 0.02  # s: moving average of the steer before differentiating; a whole
# number of the usual ECU hold periods (1, 2, 5, 10, 20 ms), so a staircase averages to its ramp


def _smoothed_rate(ts: np.ndarray, steer: np.ndarray) -> np.ndarray:
    """d(steer)/dt [rad/s] of the steer averaged over STEER_RATE_WINDOW (boxcar, centred to
    half a sample)."""
    if ts.size < 2:
        return np.zeros_like(steer)
    dt = float(np.median(np.diff(ts)))
    n = max(int(round(STEER_RATE_WINDOW / dt)), 1)
    if n > 1 and steer.size > n:
        padded = np.concatenate([np.full(n // 2, steer[0]), steer, np.full(n - 1 - n // 2, steer[-1])])
        steer = np.convolve(padded, np.ones(n) / n, mode="valid")
    return np.gradient(steer, ts)


@dataclass
class Planar7:
    """The 7-DOF model of one vehicle on a uniform road of friction ``mu``."""

    params: Planar7Params
    tyre: MagicFormulaTyre
    mu: float = 1.0
    use_mode: int = 111
    _tables: tuple = field(init=False, repr=False)

    @classmethod
    def from_vehicle(cls, vehicle: VehicleSpec, tyre: MagicFormulaTyre, mu: float = 1.0, **overrides):
        return cls(Planar7Params.from_vehicle(vehicle, **overrides), tyre, mu)

    def __post_init__(self):
        # Loaded radius: Rl = R_free - rho(Fz), the tyre's static vertical law inverted once.
        fz_tab = np.linspace(0.0, 4.0 * self.tyre.fnomin, 401)
        rho = [0.0] + [static_deflection(self.tyre, f) for f in fz_tab[1:]]
        self._tables = (fz_tab, np.array(rho))

    def _par(self) -> np.ndarray:
        p = self.params
        par = np.zeros(N_PAR)
        par[P_M], par[P_IZ], par[P_LF], par[P_LR], par[P_H] = p.mass, p.yaw_inertia, p.lf, p.lr, p.cg_height
        par[P_BF], par[P_BR], par[P_IW], par[P_KDRAG] = p.track_front, p.track_rear, p.wheel_inertia, p.drag_k
        par[P_TAU_M], par[P_TMAX], par[P_PMAX] = p.motor_tau, p.motor_max_torque, p.motor_max_power
        par[P_TREGEN], par[P_PREGEN], par[P_TAU_B] = p.regen_torque, p.regen_power, p.brake_tau
        par[P_GAIN_F], par[P_GAIN_R] = p.brake_gain_front, p.brake_gain_rear
        par[P_MU_SCALE] = self.mu / p.mu_test
        par[P_USE_MODE] = self.use_mode
        par[P_SHARE_F] = p.lr / p.wheelbase if p.lateral_share_front is None else p.lateral_share_front
        par[P_VX_FLOOR] = 0.1 * self.tyre.vxlow
        par[P_MZ_ON] = 1.0 if p.aligning_moment else 0.0
        par[P_R_FREE] = self.tyre.unloaded_radius * self.tyre.param("Q_RE0")
        par[P_W_EPS] = 0.05  # rad/s: the brake's dry friction smoothed below this spin rate
        par[P_H_AERO] = p.aero_height
        # gravity's moment through the roll on the tyres: R = R0 / (1 - m g h / K)
        if p.roll_stiffness is not None and p.roll_stiffness <= p.mass * GRAVITY * p.cg_height:
            raise ValueError(f"roll_stiffness {p.roll_stiffness:.4g} N m/rad does not hold the car up: it "
                             f"must exceed m g h = {p.mass * GRAVITY * p.cg_height:.4g} N m/rad")
        par[P_ROLL_GAIN] = (1.0 if p.roll_stiffness is None
                            else 1.0 / (1.0 - p.mass * GRAVITY * p.cg_height / p.roll_stiffness))
        par[P_SPIN_ON] = 1.0 if p.wheel_spin_moments else 0.0
        return par

    def mirror(self) -> np.ndarray:
        left = self.tyre.side == "LEFT"
        return np.array([1.0 if (i in (0, 2)) == left else -1.0 for i in range(4)])

    def simulate(self, inputs: Planar7Inputs, speed: float, t_out: np.ndarray,
                 method: str = "LSODA", rtol: float = 1e-6) -> dict[str, np.ndarray]:
        """Integrate from straight free rolling at ``speed`` [m/s]; channels on ``t_out``.

        Channel names follow the plant's (vx, vy, yaw_rate, ax, ay, beta, speed, omega_fl ...,
        fz_*, fx_*, fy_*, kappa_*, alpha_*, torque_motor_*, brake_pressure_*).
        """
        par = self._par()
        driven = np.asarray(self.params.driven, dtype=float)
        mirror = self.mirror()
        tp = self.tyre.p
        fz_tab, rho_tab = self._tables
        ts = np.ascontiguousarray(inputs.t, dtype=float)
        steer = np.ascontiguousarray(inputs.steer, dtype=float)
        torque = np.ascontiguousarray(inputs.torque, dtype=float)
        brake = np.ascontiguousarray(inputs.brake, dtype=float)
        # road-wheel steer rate (the front wheels' spin axes turn at r + delta'), from the steer
        # averaged over STEER_RATE_WINDOW: a recorded ECU trace is a staircase (10 ms holds),
        # whose raw derivative is a train of spikes the quasi-static loads would pass straight on
        steer_rate = _smoothed_rate(ts, steer)
        guess = np.zeros(2)
        out = np.zeros(N_OUT)
        aux = np.zeros(N_AUX)

        # Static loads -> free-rolling spin omega = v / Re(Fz).
        y0 = np.zeros(N_STATE)
        y0[0] = speed
        l = self.params.wheelbase
        m = self.params.mass
        static = np.array([m * GRAVITY * self.params.lr / (2 * l)] * 2 + [m * GRAVITY * self.params.lf / (2 * l)] * 2)
        for i in range(4):
            w = speed / self.tyre.unloaded_radius
            for _ in range(20):
                w = speed / effective_rolling_radius(tp, static[i], w, 0.0)
            y0[3 + i] = w

        def rhs(t, y):
            dy = np.empty(N_STATE)
            _evaluate(t, y, par, driven, mirror, tp, fz_tab, rho_tab, ts, steer, steer_rate, torque, brake,
                      guess, dy, aux, out)
            return dy

        atol = np.array([1e-6] * 3 + [1e-5] * 4 + [1e-3] * 4 + [1e-4] * 4)
        sol = solve_ivp(rhs, (float(t_out[0]), float(t_out[-1])), y0, method=method, t_eval=t_out,
                        rtol=rtol, atol=atol, max_step=0.01)
        if not sol.success:
            raise RuntimeError(f"7-DOF integration failed: {sol.message}")
        n = sol.t.size
        a = np.zeros((n, N_AUX))
        dy = np.empty(N_STATE)
        for k in range(n):
            _evaluate(sol.t[k], sol.y[:, k], par, driven, mirror, tp, fz_tab, rho_tab, ts, steer, steer_rate,
                      torque, brake, guess, dy, a[k], out)
        vx, vy, r = sol.y[0], sol.y[1], sol.y[2]
        sp = np.hypot(vx, vy)
        res = {"t": sol.t, "vx": vx, "vy": vy, "yaw_rate": r, "ax": a[:, 0], "ay": a[:, 1],
               "beta": np.where(sp > 0.1, np.arctan2(vy, vx), 0.0), "speed": sp,
               "steer": np.interp(sol.t, ts, steer)}
        for i, w in enumerate(("fl", "fr", "rl", "rr")):
            res[f"omega_{w}"] = sol.y[3 + i]
            res[f"torque_motor_{w}"] = sol.y[7 + i]
            res[f"brake_pressure_{w}"] = sol.y[11 + i]
            for j, q in enumerate(("fz", "fx", "fy", "kappa", "alpha", "mz", "my")):
                res[f"{q}_{w}"] = a[:, 2 + 4 * j + i]
        res["nfev"] = np.array([sol.nfev])
        return res
