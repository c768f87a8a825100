"""The plant's numba kernels: one physics step (:func:`step_kernel`) from MuJoCo's passive
callback, the tyre and aero forces (:func:`tyre_kernel`), the truth row (:func:`finalize_row`)
and the actuators (:func:`advance_actuators`).  See :mod:`vehsim.plant` for the step sequence
and the contact geometry.

:data:`STEP_ARRAYS` says, for each array argument of :func:`step_kernel`, its shape and type and
where the plant keeps it; the compiled callback and ``Plant`` are built from it.
"""

from __future__ import annotations

import inspect
import math

import numpy as np

from vehsim.jitcache import numba  # numba, with the kernel cache keyed to this source
from vehsim import channels as ch
from vehsim.actuators import advance_lag, advance_motor, advance_steer, fault_factors, motor_envelope
from vehsim.road import road_at
from vehsim.tyre.dahl import DYN_OUT_DFX_DVSX, DYN_OUT_FX, DYN_OUT_FY, DYN_OUT_MZ, N_DYN_OUT, dahl_tyre_step
from vehsim.tyre.lugre import lugre_distributed_step, lugre_lumped_step
from vehsim.tyre.magic_formula import (LONGVL, N_OUT, OUT_DFX_DKAPPA, OUT_FX, OUT_FY, OUT_MX,
                                       OUT_MY, OUT_MZ, Q_RE0, Q_V1, UNLOADED_RADIUS,
                                       effective_rolling_radius, steady_state, vertical_force)
from vehsim.tyre.transient import mf_transient_step
from vehsim.vehicle import GRAVITY

from .layout import (A_BRAKE_GAIN, A_DRIVEN, A_ETA, A_PRESSURE, A_PRESSURE_CMD, A_STEER, A_STEER_CMD,
                     A_STEER_MAX, A_STEER_RATE, A_TARGET, A_TORQUE, A_TORQUE_CMD, A_TORQUE_RATE,
                     BAD_QACC, BODY_ON_GROUND, F_AERO_H, F_AERO_K, F_BRAKE_A, F_CAMBER, F_DT, F_MIRROR,
                     F_MU_TEST, F_N_TSTATE, F_PRESSURE, F_QSY1, F_SPIN_FILTER, F_SPRUNG_COM,
                     F_TYRE_MODEL, F_USE_MODE, F_VXLOW, I_CG_ACC, I_CHASSIS, I_IMU_ACC, I_IMU_GYRO,
                     I_KNUCKLE, I_SPIN_DOF, I_STEER_EQ, I_STEER_QPOS, I_SUSP_QPOS, I_WHEEL, N_ROW,
                     N_TRUTH, NOT_FINITE, OK, R_CLEARANCE, R_GRAVITY_X, R_GRAVITY_Y, R_SPIN_ACC,
                     R_SPIN_PREV, ROLLOVER, RUNAWAY, S_K_FINAL, S_K_ROW, S_REC_BASE, S_STATUS, TM_DAHL, TM_LUGRE,
                     TM_MF, TM_MF_TRANSIENT)

_X, _Y, _Z = ch.TRUTH_INDEX["x"], ch.TRUTH_INDEX["y"], ch.TRUTH_INDEX["z"]
_ROLL, _PITCH, _YAW = ch.TRUTH_INDEX["roll"], ch.TRUTH_INDEX["pitch"], ch.TRUTH_INDEX["yaw"]
_VX, _VY, _VZ = ch.TRUTH_INDEX["vx"], ch.TRUTH_INDEX["vy"], ch.TRUTH_INDEX["vz"]
_P, _Q, _R = ch.TRUTH_INDEX["roll_rate"], ch.TRUTH_INDEX["pitch_rate"], ch.TRUTH_INDEX["yaw_rate"]
_AX, _AY = ch.TRUTH_INDEX["ax"], ch.TRUTH_INDEX["ay"]
_BETA, _SPEED, _T = ch.TRUTH_INDEX["beta"], ch.TRUTH_INDEX["speed"], ch.TRUTH_INDEX["t"]
_W_OMEGA, _W_KAPPA, _W_ALPHA = ch.wheel_base("omega"), ch.wheel_base("kappa"), ch.wheel_base("alpha")
_W_GAMMA, _W_FX, _W_FY, _W_FZ = ch.wheel_base("gamma"), ch.wheel_base("fx"), ch.wheel_base("fy"), ch.wheel_base("fz")
_W_MX, _W_MY, _W_MZ, _W_RE = ch.wheel_base("mx"), ch.wheel_base("my"), ch.wheel_base("mz"), ch.wheel_base("re")
_W_MU, _W_STEER, _W_SUSP = ch.wheel_base("mu_road"), ch.wheel_base("steer"), ch.wheel_base("susp_travel")
_W_TM, _W_TC, _W_TB = ch.wheel_base("torque_motor"), ch.wheel_base("torque_cmd"), ch.wheel_base("torque_brake")
_W_PB = ch.wheel_base("brake_pressure")
_IMU_F, _IMU_W = ch.TRUTH_INDEX["imu_fx"], ch.TRUTH_INDEX["imu_wx"]


@numba.njit(cache=True)
def _dynamic_tyre(model, tyre_p, dyn_p, state, advance, n, fz, mu, vx, vy, omega, re, gamma, side,
                  loaded_radius, pressure, use_mode, fpar, out, dyn_out):
    """Forces of a dynamic tyre model for one wheel: (fx, fy, mx, my, mz, spin damping).

    Slip velocities in the models' convention: vsx = omega Re - Vx, vsy = -Vy. The Magic
    Formula inside the transient model sees the mirrored wheel (side = -1) like the steady one;
    Dahl and LuGre are symmetric. ``state`` is [after this step | before it] (n each).
    """
    if advance:
        state[n:2 * n] = state[:n]
    else:
        state[:n] = state[n:2 * n]
    cur = state[:n]
    vsx, vsy = omega * re - vx, -vy
    dt = fpar[F_DT]
    mx = my = 0.0
    if model == TM_MF_TRANSIENT:
        mf_transient_step(tyre_p, dyn_p, cur, fz, mu, mu, vx, side * vy, vsx, side * vsy,
                          side * gamma, omega, pressure, use_mode, dt, out, dyn_out)
        mx, my = side * out[OUT_MX], out[OUT_MY] * math.copysign(1.0, omega)
    else:
        if model == TM_DAHL:
            dahl_tyre_step(dyn_p, cur, fz, mu, vx, vy, vsx, vsy, dt, dyn_out)
        elif model == TM_LUGRE:
            lugre_lumped_step(dyn_p, cur, fz, mu, vx, vy, vsx, vsy, dt, dyn_out)
        else:
            lugre_distributed_step(dyn_p, cur, fz, mu, vx, vy, vsx, vsy, dt, dyn_out)
        # Rolling resistance of the friction models: the .tir's QSY1, faded to zero at rest
        # (a moment that opposes rolling, never one that drives a stopped wheel).
        r0 = tyre_p[UNLOADED_RADIUS]
        my = -fpar[F_QSY1] * r0 * max(fz, 0.0) * max(min(omega * r0 / 0.1, 1.0), -1.0)
    fx = dyn_out[DYN_OUT_FX]
    fy = dyn_out[DYN_OUT_FY] * (side if model == TM_MF_TRANSIENT else 1.0)
    mz = dyn_out[DYN_OUT_MZ] * (side if model == TM_MF_TRANSIENT else 1.0)
    # -dT/domega of the spin torque -Rl Fx, with dvsx/domega = Re.
    damping = max(loaded_radius * re * dyn_out[DYN_OUT_DFX_DVSX], 0.0)
    return fx, fy, mx, my, mz, damping


# The sections of tyre_kernel below are inlined into it in numba's IR (inline="always"), so
# splitting it costs no calls and no refcounting of the arrays they are handed.
@numba.njit(cache=True, inline="always")
def _contact_frame(zr, dzdx, dzdy, cz, ax_, ay_, az_):
    """The road plane under a wheel and the wheel's contact frame (module docstring of
    :mod:`vehsim.plant`), from the road height ``zr`` and slopes under the centre, the
    centre's height ``cz`` and the spin axis a.

    Returns (n, gamma, loaded radius, contact point p relative to the centre, heading x_w,
    lateral y_w), the vectors as world components.
    """
    inv = 1.0 / math.sqrt(dzdx * dzdx + dzdy * dzdy + 1.0)
    nx, ny, nz = -dzdx * inv, -dzdy * inv, inv
    dist = (cz - zr) * nz  # centre to road plane along n
    sin_g = ax_ * nx + ay_ * ny + az_ * nz
    sin_g = min(max(sin_g, -0.99), 0.99)
    gamma = math.asin(sin_g)
    cos_g = math.sqrt(1.0 - sin_g * sin_g)
    loaded_radius = dist / cos_g
    # Contact point relative to the centre: loaded radius along the wheel plane's downward
    # radial direction -(n - (n.a) a).
    dx_, dy_, dz_ = -(nx - sin_g * ax_), -(ny - sin_g * ay_), -(nz - sin_g * az_)
    s = loaded_radius / math.sqrt(dx_ * dx_ + dy_ * dy_ + dz_ * dz_)
    px, py, pz = dx_ * s, dy_ * s, dz_ * s
    # Heading x_w = a x n, lateral y_w = n x x_w (both in the road plane).
    xwx, xwy, xwz = ay_ * nz - az_ * ny, az_ * nx - ax_ * nz, ax_ * ny - ay_ * nx
    s = 1.0 / math.sqrt(xwx * xwx + xwy * xwy + xwz * xwz)
    xwx, xwy, xwz = xwx * s, xwy * s, xwz * s
    ywx, ywy, ywz = ny * xwz - nz * xwy, nz * xwx - nx * xwz, nx * xwy - ny * xwx
    return nx, ny, nz, gamma, loaded_radius, px, py, pz, xwx, xwy, xwz, ywx, ywy, ywz


@numba.njit(cache=True, inline="always")
def _tyre_forces(tyre_p, dyn_p, state, advance, fpar, i, fz, mu, kappa, alpha, gamma, vx, vy, omega, re,
                 loaded_radius, vx_den, out, dyn_out):
    """Tyre forces and moments of wheel ``i`` in its contact frame (fx, fy, mx, my, mz) and the
    spin damping D = -dT/domega: the dynamic model of F_TYRE_MODEL, else the steady Magic
    Formula (nothing without load). ``state`` is the wheel's dynamic tyre state."""
    model = int(fpar[F_TYRE_MODEL])
    pressure = fpar[F_PRESSURE]
    use_mode = int(fpar[F_USE_MODE])
    if model != TM_MF:
        return _dynamic_tyre(model, tyre_p, dyn_p, state, advance, int(fpar[F_N_TSTATE]), fz, mu / fpar[F_MU_TEST],
                             vx, vy, omega, re, gamma * fpar[F_CAMBER], fpar[F_MIRROR + i], loaded_radius,
                             pressure, use_mode, fpar, out, dyn_out)
    if not fz > 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    # A wheel on the other side than the file's is the mirror image: alpha, gamma,
    # Fy, Mx and Mz change sign (as TYRESIDE is handled in ADAMS/MF-Tyre).
    side = fpar[F_MIRROR + i]
    scale = mu / fpar[F_MU_TEST]
    steady_state(tyre_p, fz, kappa, side * alpha, side * gamma * fpar[F_CAMBER], 0.0, vx,
                 pressure, omega, scale, scale, use_mode, out)
    # -dT/domega of the tyre torque -Rl Fx, with dkappa/domega = Re / vx_den.
    spin_damping = max(loaded_radius * re * out[OUT_DFX_DKAPPA] / vx_den, 0.0)
    return (out[OUT_FX], side * out[OUT_FY], side * out[OUT_MX], out[OUT_MY], side * out[OUT_MZ],
            spin_damping)


@numba.njit(cache=True, inline="always")
def _chassis_truth(xmat, cvel, com, chassis, road_f, road_h, road_p, row):
    """Chassis position, attitude (Z-Y-X Euler) and velocities in the chassis frame into ``row``,
    with the scratch slots for the accelerometer (R[2, 0:2]) and the clearance check."""
    r00, r01, r02 = xmat[chassis, 0], xmat[chassis, 1], xmat[chassis, 2]
    r10, r11, r12 = xmat[chassis, 3], xmat[chassis, 4], xmat[chassis, 5]
    r20, r21, r22 = xmat[chassis, 6], xmat[chassis, 7], xmat[chassis, 8]
    row[_X], row[_Y], row[_Z] = com[0], com[1], com[2]
    row[R_GRAVITY_X], row[R_GRAVITY_Y] = r20, r21
    row[R_CLEARANCE] = com[2] - road_at(road_f, road_h, road_p, com[0], com[1])[0]
    row[_YAW] = math.atan2(r10, r00)
    row[_PITCH] = math.asin(min(max(-r20, -1.0), 1.0))
    row[_ROLL] = math.atan2(r21, r22)
    vwx, vwy, vwz = cvel[chassis, 3], cvel[chassis, 4], cvel[chassis, 5]
    wwx, wwy, wwz = cvel[chassis, 0], cvel[chassis, 1], cvel[chassis, 2]
    vx = r00 * vwx + r10 * vwy + r20 * vwz
    vy = r01 * vwx + r11 * vwy + r21 * vwz
    row[_VX], row[_VY] = vx, vy
    row[_VZ] = r02 * vwx + r12 * vwy + r22 * vwz
    row[_P] = r00 * wwx + r10 * wwy + r20 * wwz
    row[_Q] = r01 * wwx + r11 * wwy + r21 * wwz
    row[_R] = r02 * wwx + r12 * wwy + r22 * wwz
    speed = math.sqrt(vx * vx + vy * vy)
    row[_SPEED] = speed
    row[_BETA] = math.atan2(vy, vx) if speed > 0.1 else 0.0


@numba.njit(cache=True, inline="always")
def _aero_drag(xpos, xmat, cvel, com, chassis, fpar, xfrc):
    """Aerodynamic drag against the horizontal velocity, on a line fpar[F_AERO_H] above the
    CG, as a wrench at the chassis COM into ``xfrc``."""
    r00, r01, r02 = xmat[chassis, 0], xmat[chassis, 1], xmat[chassis, 2]
    r10, r11, r12 = xmat[chassis, 3], xmat[chassis, 4], xmat[chassis, 5]
    r20, r21, r22 = xmat[chassis, 6], xmat[chassis, 7], xmat[chassis, 8]
    vwx, vwy = cvel[chassis, 3], cvel[chassis, 4]
    vh = math.sqrt(vwx * vwx + vwy * vwy)
    k = fpar[F_AERO_K] * vh
    fax, fay = -k * vwx, -k * vwy
    # Lever from the chassis COM (where xfrc acts) to the drag line: the total CG plus
    # F_AERO_H along the chassis z axis.
    hz = fpar[F_AERO_H]
    sx, sy, sz = fpar[F_SPRUNG_COM], fpar[F_SPRUNG_COM + 1], fpar[F_SPRUNG_COM + 2]
    lx = com[0] - xpos[chassis, 0] + r02 * hz - (r00 * sx + r01 * sy + r02 * sz)
    ly = com[1] - xpos[chassis, 1] + r12 * hz - (r10 * sx + r11 * sy + r12 * sz)
    lz = com[2] - xpos[chassis, 2] + r22 * hz - (r20 * sx + r21 * sy + r22 * sz)
    xfrc[chassis, 0] = fax
    xfrc[chassis, 1] = fay
    xfrc[chassis, 2] = 0.0
    xfrc[chassis, 3] = -lz * fay
    xfrc[chassis, 4] = lz * fax
    xfrc[chassis, 5] = lx * fay - ly * fax


@numba.njit(cache=True)
def tyre_kernel(xpos, xmat, cvel, subtree_com, qpos, qvel, xfrc, qfrc_passive, dof_damping, idx,
                tyre_p, road_f, road_h, road_p, fpar, dyn_p, tstate, advance, row, out, dyn_out):
    """Tyre and aero forces at the current kinematics into ``xfrc`` (world frame, at body COMs).

    Also writes the kinematic truth channels of this instant into ``row``; ``out`` is the
    Magic Formula's output scratch (N_OUT,), ``dyn_out`` the dynamic models' (N_DYN_OUT,).

    Dynamic tyre models (F_TYRE_MODEL > 0) keep a state per wheel in ``tstate[i]``: the
    first half is the state after this step, the second half the state before it. Only the
    first call of a step (``advance``) moves the state on; any further forward pass of the
    same step restarts from the saved state, so forces never depend on how often MuJoCo
    evaluates a step.

    Wheel spin is stiff at low speed: the slip force's damping of the spin,
    D = -dT/domega = Rl Re (dFx/dkappa) / Vx, exceeds 2 Iw / dt below a few m/s, and an
    explicit force update would oscillate. So D goes to MuJoCo as the spin joint's damping,
    which ``implicitfast`` integrates implicitly, and the damper torque MuJoCo computed with
    it this step is added back: the torque at the current state stays exact and the step is
    the linearly implicit Euler step (M + dt D) dv = dt f(v), stable for any D >= 0. dFx/dkappa
    is the Magic Formula's local slip stiffness at the operating point (0 past the peak, where
    the slip is physically unstable anyway).

    The implicit step alone would add dt D to the wheel's inertia for any sustained spin
    acceleration (a launch at 1 m/s with D dt of 6 kg m^2 on a 1.2 kg m^2 wheel reached its
    speed 15 % late at 1 ms). So the torque dt D w' is handed back, with w' the spin
    acceleration low-passed over SPIN_FILTER_TAU (10 ms): slow accelerations see the true
    inertia, fast (stiff) components stay implicitly damped. Launch and braking at 1 ms then
    agree with 0.1 ms to about 0.5 %.
    """
    chassis = idx[I_CHASSIS]
    com = subtree_com[chassis]
    pressure = fpar[F_PRESSURE]
    vx_floor = 0.1 * fpar[F_VXLOW]
    for i in range(4):
        b = idx[I_WHEEL + i]
        cx, cy, cz = xpos[b, 0], xpos[b, 1], xpos[b, 2]
        # Spin axis a: the wheel body's y axis (column 1 of the row-major rotation matrix).
        ax_, ay_, az_ = xmat[b, 1], xmat[b, 4], xmat[b, 7]
        # Wheel-centre velocity: cvel is [angular, linear] with linear at the root's subtree COM.
        wx, wy, wz = cvel[b, 0], cvel[b, 1], cvel[b, 2]
        rx, ry, rz = cx - com[0], cy - com[1], cz - com[2]
        vcx = cvel[b, 3] + wy * rz - wz * ry
        vcy = cvel[b, 4] + wz * rx - wx * rz
        vcz = cvel[b, 5] + wx * ry - wy * rx
        kb = idx[I_KNUCKLE + i]  # the wheel carrier: body rotation without the spin
        kx, ky, kz = cvel[kb, 0], cvel[kb, 1], cvel[kb, 2]

        zr, dzdx, dzdy, mu = road_at(road_f, road_h, road_p, cx, cy)
        nx, ny, nz, gamma, loaded_radius, px, py, pz, xwx, xwy, xwz, ywx, ywy, ywz = _contact_frame(
            zr, dzdx, dzdy, cz, ax_, ay_, az_)
        # Slip velocities of the contact point moving with the carrier (TYDEX point C):
        # body roll and pitch rates move it relative to the centre.
        vpx = vcx + ky * pz - kz * py
        vpy = vcy + kz * px - kx * pz
        vpz = vcz + kx * py - ky * px
        vx = vpx * xwx + vpy * xwy + vpz * xwz
        vy = vpx * ywx + vpy * ywy + vpz * ywz
        deflection_rate = -(vcx * nx + vcy * ny + vcz * nz)
        omega = wx * ax_ + wy * ay_ + wz * az_

        # Deflection from the free-spinning radius R0 (Q_RE0 + Q_V1 (omega R0 / V0)^2).
        r0 = tyre_p[UNLOADED_RADIUS]
        romega = r0 * (tyre_p[Q_RE0] + tyre_p[Q_V1] * (omega * r0 / tyre_p[LONGVL]) ** 2)
        rho = romega - loaded_radius
        fz = 0.0
        if rho > 0.0:
            fz = vertical_force(tyre_p, rho, deflection_rate, omega, row[_W_FX + i], row[_W_FY + i],
                                gamma, pressure)
        re = effective_rolling_radius(tyre_p, max(fz, 0.0), omega, pressure)
        # ISO/TYDEX: kappa = -(Vx - omega Re) / Vx with the signed Vx (MFeval flips Fx for Vx < 0).
        vx_den = vx if abs(vx) >= vx_floor else math.copysign(vx_floor, vx)
        kappa = (omega * re - vx) / vx_den
        alpha = math.atan2(vy, abs(vx))
        fx, fy, mx, my, mz, spin_damping = _tyre_forces(
            tyre_p, dyn_p, tstate[i], advance, fpar, i, fz, mu, kappa, alpha, gamma, vx, vy, omega, re,
            loaded_radius, vx_den, out, dyn_out)
        dof = idx[I_SPIN_DOF + i]
        qfrc_passive[dof] += dof_damping[dof] * qvel[dof]  # undo MuJoCo's explicit damper torque
        # The implicit step adds dt D to the wheel's inertia for sustained spin accelerations;
        # hand that torque back for the slow (low-passed) part of the acceleration.
        qfrc_passive[dof] += spin_damping * fpar[F_DT] * row[R_SPIN_ACC + i]
        dof_damping[dof] = spin_damping

        # Force at the contact point, moments about the wheel axes, as a wrench at the centre.
        fwx = fx * xwx + fy * ywx + fz * nx
        fwy = fx * xwy + fy * ywy + fz * ny
        fwz = fx * xwz + fy * ywz + fz * nz
        xfrc[b, 0] = fwx
        xfrc[b, 1] = fwy
        xfrc[b, 2] = fwz
        xfrc[b, 3] = py * fwz - pz * fwy + mx * xwx + my * ywx + mz * nx
        xfrc[b, 4] = pz * fwx - px * fwz + mx * xwy + my * ywy + mz * ny
        xfrc[b, 5] = px * fwy - py * fwx + mx * xwz + my * ywz + mz * nz

        row[_W_OMEGA + i] = qvel[idx[I_SPIN_DOF + i]]
        row[_W_KAPPA + i] = kappa
        row[_W_ALPHA + i] = alpha
        row[_W_GAMMA + i] = gamma
        row[_W_FX + i] = fx
        row[_W_FY + i] = fy
        row[_W_FZ + i] = fz
        row[_W_MX + i] = mx
        row[_W_MY + i] = my
        row[_W_MZ + i] = mz
        row[_W_RE + i] = re
        row[_W_MU + i] = mu
        row[_W_SUSP + i] = qpos[idx[I_SUSP_QPOS + i]]
        sq = idx[I_STEER_QPOS + i]
        row[_W_STEER + i] = qpos[sq] if sq >= 0 else 0.0

    _chassis_truth(xmat, cvel, com, chassis, road_f, road_h, road_p, row)
    _aero_drag(xpos, xmat, cvel, com, chassis, fpar, xfrc)


@numba.njit(cache=True)
def finalize_row(sensordata, qvel, idx, act, row, rec, k, base, dt):
    """Complete the truth row of step ``k`` and store it as ``rec[k - base]`` (``base``: the
    step in row 0 of the record chunk); returns a status code.

    Called once per step, before the actuators advance: the accelerometer and gyro values in
    ``sensordata`` and the actuator outputs are still those of step k.
    """
    a = idx[I_CG_ACC]
    # Accelerometer = R^T (a - g): add back R^T g, g = (0, 0, -GRAVITY) (R of step k, saved).
    row[_T] = k * dt
    row[_AX] = sensordata[a] - GRAVITY * row[R_GRAVITY_X]
    row[_AY] = sensordata[a + 1] - GRAVITY * row[R_GRAVITY_Y]
    for j in range(3):
        row[_IMU_F + j] = sensordata[idx[I_IMU_ACC] + j]
        row[_IMU_W + j] = sensordata[idx[I_IMU_GYRO] + j]
    for i in range(4):
        row[_W_TM + i] = act[A_ETA, i] * act[A_TORQUE, i] * act[A_DRIVEN, i]
        row[_W_TC + i] = act[A_TORQUE_CMD, i]
        row[_W_PB + i] = act[A_PRESSURE, i]
        row[_W_TB + i] = act[A_PRESSURE, i] * act[A_BRAKE_GAIN, i]
    rec[k - base, :] = row[:N_TRUTH]

    for j in range(qvel.shape[0]):
        if not math.isfinite(qvel[j]):
            return NOT_FINITE
    for j in range(N_TRUTH):
        if not math.isfinite(row[j]):
            return NOT_FINITE
    if row[_SPEED] > 150.0:
        return RUNAWAY
    if abs(row[_ROLL]) > 1.2 or abs(row[_PITCH]) > 1.2:
        return ROLLOVER
    if row[R_CLEARANCE] < 0.05:
        return BODY_ON_GROUND
    return OK


@numba.njit(cache=True)
def finalize_last(st, sensordata, qvel, idx, act, row, rec, dt):
    """After MuJoCo's loop: complete the row of the last step unless done (the next step's
    callback would otherwise, :func:`step_kernel`) or the run has diverged; the status code."""
    k = int(st[S_K_ROW])
    if st[S_STATUS] == OK and st[S_K_FINAL] < k:
        st[S_STATUS] = finalize_row(sensordata, qvel, idx, act, row, rec, k, int(st[S_REC_BASE]), dt)
        st[S_K_FINAL] = k
    return int(st[S_STATUS])


@numba.njit(cache=True)
def set_command(act, torque, brake_pressure, steer_fl, steer_fr, steer_rl, steer_rr, max_pressure):
    """The actuators' targets: wheel torques [N m] (4,), brake pressures [bar] (4,, clipped to
    0..``max_pressure``), road-wheel steer angles [rad] (scalars: an ECU command has one per
    axle, and no array is built for it)."""
    for i in range(4):
        act[A_TORQUE_CMD, i] = torque[i]
        act[A_PRESSURE_CMD, i] = min(max(brake_pressure[i], 0.0), max_pressure)
    act[A_STEER_CMD, 0], act[A_STEER_CMD, 1] = steer_fl, steer_fr
    act[A_STEER_CMD, 2], act[A_STEER_CMD, 3] = steer_rl, steer_rr


@numba.njit(cache=True)
def advance_actuators(t, qvel, qfrc_applied, frictionloss, eq_data, idx, fpar, motor_par, faults, act):
    """Advance every actuator state one step, to time ``t``, and hand the outputs to MuJoCo.

    The motor torque (qfrc_applied) acts in this step; brake friction and steer equalities
    enter MuJoCo's constraints, which it built before the callback: they act from the next
    forward pass, i.e. the next step (one step of actuation delay, 1 ms) when the plant is
    stepped by ``Plant.advance``; an extra ``mj_forward`` between steps would apply them one
    step earlier.
    """
    fault_factors(t, faults, act[A_ETA])
    for i in range(4):
        omega = qvel[idx[I_SPIN_DOF + i]]
        act[A_TARGET, i] = motor_envelope(act[A_TORQUE_CMD, i], omega, motor_par) * act[A_DRIVEN, i]
    advance_motor(act[A_TORQUE], act[A_TORQUE_RATE], act[A_TARGET], motor_par)
    advance_lag(act[A_PRESSURE], act[A_PRESSURE_CMD], fpar[F_BRAKE_A])
    advance_steer(act[A_STEER], act[A_STEER_CMD], act[A_STEER_MAX], act[A_STEER_RATE], fpar[F_DT])
    for i in range(4):
        dof = idx[I_SPIN_DOF + i]
        qfrc_applied[dof] = act[A_ETA, i] * act[A_TORQUE, i]
        frictionloss[dof] = act[A_PRESSURE, i] * act[A_BRAKE_GAIN, i]
        e = idx[I_STEER_EQ + i]
        if e >= 0:
            eq_data[e, 0] = act[A_STEER, i]


@numba.njit(cache=True)
def step_kernel(t, xpos, xmat, cvel, subtree_com, qpos, qvel, xfrc, qfrc_passive, qfrc_applied,
                sensordata, dof_damping, frictionloss, eq_data, idx, tyre_p, road_f, road_h, road_p,
                fpar, motor_par, faults, act, dyn_p, tstate, scratch, rec):
    """Everything the plant does in one physics step, from MuJoCo's passive-force callback.

    On the first call of a new step k: finish and store the row of step k - 1, check it for
    divergence, advance the actuators once. Then (every call) the tyre and aero forces of the
    current kinematics, and the kinematic part of row k. State advances are keyed to the step
    number from ``t``, so extra forward passes (mj_forward) never advance anything twice.
    """
    row = scratch[:N_ROW]
    out = scratch[N_ROW:N_ROW + N_OUT]
    dyn_out = scratch[N_ROW + N_OUT:N_ROW + N_OUT + N_DYN_OUT]
    st = scratch[N_ROW + N_OUT + N_DYN_OUT:]
    if st[S_STATUS] != OK:
        return
    dt = fpar[F_DT]
    k = int(round(t / dt))
    k_row = int(st[S_K_ROW])
    if k < k_row:  # time went back: MuJoCo reset the state after a bad acceleration
        st[S_STATUS] = BAD_QACC
        return
    new_step = k > k_row
    if new_step and k_row >= 0:
        if st[S_K_FINAL] < k_row:
            status = finalize_row(sensordata, qvel, idx, act, row, rec, k_row, int(st[S_REC_BASE]), dt)
            st[S_K_FINAL] = k_row
            if status != OK:
                st[S_STATUS] = status
                return
        advance_actuators(t, qvel, qfrc_applied, frictionloss, eq_data, idx, fpar, motor_par, faults, act)
        for i in range(4):
            w = qvel[idx[I_SPIN_DOF + i]]
            w_prev = row[R_SPIN_PREV + i]
            if math.isfinite(w_prev):
                row[R_SPIN_ACC + i] += fpar[F_SPIN_FILTER] * ((w - w_prev) / dt - row[R_SPIN_ACC + i])
            row[R_SPIN_PREV + i] = w
    tyre_kernel(xpos, xmat, cvel, subtree_com, qpos, qvel, xfrc, qfrc_passive, dof_damping, idx,
                tyre_p, road_f, road_h, road_p, fpar, dyn_p, tstate, new_step, row, out, dyn_out)
    st[S_K_ROW] = k



# ---- the arrays of step_kernel ----------------------------------------------------------------
# Every array argument of step_kernel after t, in its order: (name, ndim, dtype, where the Plant
# keeps it, as an attribute path). Plant._args is assembled from the paths and the compiled
# callback views the arrays by this table, so adding or reordering an array is this one line
# (with the kernel's own parameter); the check below keeps the two in step.
STEP_ARRAYS = (
    ("xpos", 2, np.float64, "data.xpos"),
    ("xmat", 2, np.float64, "data.xmat"),
    ("cvel", 2, np.float64, "data.cvel"),
    ("subtree_com", 2, np.float64, "data.subtree_com"),
    ("qpos", 1, np.float64, "data.qpos"),
    ("qvel", 1, np.float64, "data.qvel"),
    ("xfrc", 2, np.float64, "data.xfrc_applied"),
    ("qfrc_passive", 1, np.float64, "data.qfrc_passive"),
    ("qfrc_applied", 1, np.float64, "data.qfrc_applied"),
    ("sensordata", 1, np.float64, "data.sensordata"),
    ("dof_damping", 1, np.float64, "model.dof_damping"),
    ("frictionloss", 1, np.float64, "model.dof_frictionloss"),
    ("eq_data", 2, np.float64, "model.eq_data"),
    ("idx", 1, np.int64, "idx"),
    ("tyre_p", 1, np.float64, "tyre.p"),
    ("road_f", 2, np.float64, "road_f"),
    ("road_h", 1, np.float64, "road_h"),
    ("road_p", 2, np.float64, "road_p"),
    ("fpar", 1, np.float64, "fpar"),
    ("motor_par", 1, np.float64, "actuators.motor"),
    ("faults", 2, np.float64, "actuators.faults"),
    ("act", 2, np.float64, "act"),
    ("dyn_p", 1, np.float64, "dyn_p"),
    ("tstate", 2, np.float64, "tstate"),
    ("scratch", 1, np.float64, "scratch"),
    ("rec", 2, np.float64, "record"),
)
STEP_ARRAY_NAMES = tuple(a[0] for a in STEP_ARRAYS)
assert tuple(inspect.signature(step_kernel.py_func).parameters)[1:] == STEP_ARRAY_NAMES, \
    "STEP_ARRAYS must list step_kernel's arguments after t, in order"
