"""The :class:`Plant`: the MuJoCo car, its tyres on the road and its actuators, stepped by
MuJoCo's own loop with :func:`~vehsim.plant.kernel.step_kernel` in the passive callback."""

from __future__ import annotations

import math
from operator import attrgetter

import mujoco
import numpy as np

from vehsim.actuators import ActuatorSet, FaultEvent
from vehsim.model import build_spec, compile_model
from vehsim.road import Road
from vehsim.tyre.dahl import N_DYN_OUT
from vehsim.tyre.magic_formula import N_OUT, MagicFormulaTyre, effective_rolling_radius
from vehsim.tyre.models import TYRE_MODELS, TyreModel
from vehsim.vehicle import VehicleSpec

from .kernel import STEP_ARRAY_NAMES, STEP_ARRAYS, finalize_last, set_command, step_kernel
from .initial import InitialState  # noqa: F401  (re-exported: the plant's start state)
from .layout import (A_BRAKE_GAIN, A_DRIVEN, A_ETA, A_STEER_MAX,
                     A_STEER_RATE, A_TORQUE, F_AERO_H, F_AERO_K, F_BRAKE_A, F_CAMBER,
                     F_DT, F_MIRROR, F_MU_TEST, F_N_TSTATE, F_PRESSURE, F_QSY1, F_SPIN_FILTER,
                     F_SPRUNG_COM, F_TYRE_MODEL, F_USE_MODE, F_VXLOW, I_CG_ACC, I_CHASSIS, I_CLOCK,
                     I_IMU_ACC, I_IMU_GYRO, I_KNUCKLE, I_SPIN_DOF, I_STEER_EQ, I_STEER_QPOS,
                     I_SUSP_QPOS, I_WHEEL, N_ACT, N_FPAR, N_IDX, N_ROW, N_STATE, N_TRUTH, R_SPIN_PREV, S_K_FINAL, S_K_ROW, S_REC_BASE, SPIN_FILTER_TAU)
from .routing import attached, publish

_REC = STEP_ARRAY_NAMES.index("rec")


def _quat_zyx(yaw: float, pitch: float, roll: float) -> list[float]:
    """Unit quaternion (w, x, y, z) of the Z-Y-X Euler angles [rad]."""
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    return [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]


class Plant:
    """The true vehicle on its road. Only the run loop talks to it; the ECU never does."""

    def __init__(self, vehicle: VehicleSpec, tyre: MagicFormulaTyre, road: Road, *,
                 dt: float = 1e-3, imu_position=(0.0, 0.0, 0.0), stiff_suspension: bool = False,
                 faults: tuple[FaultEvent, ...] = (), use_mode: int = 111, tyre_camber: bool = True,
                 tyre_model: "TyreModel | None" = None):
        tyre_model = tyre_model or TyreModel()
        self.vehicle, self.tyre, self.road, self.dt = vehicle, tyre, road, dt
        spec, self.geometry = build_spec(vehicle, tyre, dt,
                                         imu_position, stiff_suspension)
        self.model, self.index = compile_model(spec)
        self.data = mujoco.MjData(self.model)
        # views of MjData's buffers, made once (each attribute access makes a new array)
        self._sensordata, self._qvel = self.data.sensordata, self.data.qvel
        self.actuators = ActuatorSet.from_vehicle(vehicle, dt, faults)

        ix = self.index
        self.idx = np.zeros(N_IDX, dtype=np.int64)
        self.idx[I_CHASSIS] = ix.chassis_body
        self.idx[I_WHEEL:I_WHEEL + 4] = ix.wheel_bodies
        self.idx[I_SPIN_DOF:I_SPIN_DOF + 4] = ix.spin_dof
        self.idx[I_SUSP_QPOS:I_SUSP_QPOS + 4] = ix.susp_qpos
        self.idx[I_STEER_QPOS:I_STEER_QPOS + 4] = ix.steer_qpos
        self.idx[I_STEER_EQ:I_STEER_EQ + 4] = ix.steer_eq
        self.idx[I_CG_ACC] = ix.cg_accel_adr
        self.idx[I_IMU_ACC] = ix.accel_adr
        self.idx[I_IMU_GYRO] = ix.gyro_adr
        self.idx[I_KNUCKLE:I_KNUCKLE + 4] = ix.knuckle_bodies
        self.idx[I_CLOCK] = ix.clock_adr

        self.fpar = np.zeros(N_FPAR)
        self.fpar[F_MU_TEST] = vehicle.wheel.mu_test
        self.fpar[F_USE_MODE] = use_mode
        self.fpar[F_AERO_K] = 0.5 * vehicle.aero.air_density * vehicle.aero.drag_area
        self.fpar[F_AERO_H] = vehicle.aero.centre_height
        self.fpar[F_VXLOW] = tyre.vxlow
        self.fpar[F_PRESSURE] = 0.0
        self.fpar[F_DT] = dt
        self.fpar[F_BRAKE_A] = self.actuators.brake_a
        self.fpar[F_CAMBER] = 1.0 if tyre_camber else 0.0
        self.fpar[F_SPRUNG_COM:F_SPRUNG_COM + 3] = self.geometry.sprung_cg
        self.fpar[F_SPIN_FILTER] = 1.0 - math.exp(-dt / SPIN_FILTER_TAU)
        file_left = tyre.side == "LEFT"
        self.fpar[F_MIRROR:F_MIRROR + 4] = [1.0 if (w in ("fl", "rl")) == file_left else -1.0
                                            for w in ("fl", "fr", "rl", "rr")]

        self.act = np.zeros((N_ACT, 4))
        self.act[A_ETA] = 1.0
        self.act[A_DRIVEN] = self.actuators.driven
        self.act[A_BRAKE_GAIN] = self.actuators.brake_gain
        self.act[A_STEER_MAX] = self.actuators.steer_max
        self.act[A_STEER_RATE] = self.actuators.steer_rate

        self.scratch = np.zeros(N_ROW + N_OUT + N_DYN_OUT + N_STATE)
        self.row = self.scratch[:N_ROW]
        self._state = self.scratch[N_ROW + N_OUT + N_DYN_OUT:]
        self.tyre_model = tyre_model
        self.fpar[F_TYRE_MODEL] = TYRE_MODELS.index(tyre_model.name)
        self.fpar[F_QSY1] = tyre.param("QSY1")
        n_state = tyre_model.state_size
        self.fpar[F_N_TSTATE] = n_state
        self.tstate = np.zeros((4, 2 * max(n_state, 1)))
        self.dyn_p = tyre_model.vector()
        self.road_f, self.road_h, self.road_p = road.kernel_args
        self.record = np.zeros((1, N_TRUTH))  # where truth rows go; advance() swaps in the caller's
        # Every array of the step kernel (kernel.STEP_ARRAYS), bound once: each attribute
        # access on MjData builds a new numpy view.
        self._args = [attrgetter(path)(self) for _, _, _, path in STEP_ARRAYS]

    def _passive(self):
        """The passive-force callback's work for this plant (see :func:`step_kernel`)."""
        step_kernel(self.data.time, *self._args)

    def reset(self, init: InitialState) -> None:
        """Put the car at ride height on the road at ``init``, rolling freely at ``init.speed``.

        The chassis is aligned with the plane through the road heights under the four wheels
        (on a grade it starts pitched with the road, not level) and moves along that plane.
        """
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        c, s = math.cos(init.yaw), math.sin(init.yaw)
        xy = self.geometry.wheel_centres[:, :2] @ np.array([[c, s], [-s, c]]) + [init.x, init.y]
        z = self.road.height(xy[:, 0], xy[:, 1])
        # Least-squares plane z = z0 + gx (x - x0) + gy (y - y0) through the four contact points.
        a = np.column_stack([np.ones(4), xy[:, 0] - init.x, xy[:, 1] - init.y])
        z0, gx, gy = np.linalg.lstsq(a, z, rcond=None)[0]
        along, left = gx * c + gy * s, -gx * s + gy * c   # slopes along and across the heading
        pitch = -math.atan(along)                         # + nose down: uphill is negative
        roll = math.atan(left * math.cos(pitch))          # + right side down: left side up
        n_z = 1.0 / math.sqrt(1.0 + gx * gx + gy * gy)
        d.qpos[0:3] = [init.x, init.y, z0 + self.vehicle.mass.cg_height / n_z]
        d.qpos[3:7] = _quat_zyx(init.yaw, pitch, roll)
        heading = np.array([c, s, along])
        d.qvel[0:3] = init.speed * heading / np.linalg.norm(heading)
        # Free rolling: spin at speed / Re with Re at the static load.
        r0 = self.tyre.unloaded_radius
        re = np.array([effective_rolling_radius(self.tyre.p, fz, init.speed / r0, 0.0)
                       for fz in self.geometry.static_loads])
        d.qvel[self.index.spin_dof] = init.speed / re
        d.xfrc_applied[:] = 0.0
        d.qfrc_applied[:] = 0.0
        m.dof_frictionloss[self.index.spin_dof] = 0.0
        m.dof_damping[self.index.spin_dof] = 0.0
        self.act[A_TORQUE:A_ETA] = 0.0
        self.act[A_ETA] = 1.0
        self.scratch[:] = 0.0
        self.tstate[:] = 0.0
        self.row[R_SPIN_PREV:R_SPIN_PREV + 4] = math.nan
        self._state[S_K_ROW] = self._state[S_K_FINAL] = -1.0
        self._state[S_REC_BASE] = 0.0
        with attached(self):
            mujoco.mj_forward(m, d)

    def command(self, torque, brake_pressure, steer) -> None:
        """Set actuator targets: wheel torques [N m] (4,), pressures [bar] (4,), steer [rad] (4,)."""
        s = np.asarray(steer, float)
        set_command(self.act, np.asarray(torque, float), np.asarray(brake_pressure, float),
                    s[0], s[1], s[2], s[3], self.actuators.max_pressure)

    def command_axles(self, torque: np.ndarray, brake_pressure: np.ndarray, steer_front: float,
                      steer_rear: float) -> None:
        """:meth:`command` with one steer angle per axle [rad] (an ActuatorCommand's form), in
        one compiled call: the ECU's hot path. ``torque`` and ``brake_pressure``: (4,) float."""
        set_command(self.act, torque, brake_pressure, steer_front, steer_front, steer_rear, steer_rear,
                    self.actuators.max_pressure)

    def advance(self, rec: np.ndarray, steps: int) -> int:
        """Run ``steps`` physics steps (MuJoCo's own loop) and store each step's truth row.

        Row k - base of ``rec`` gets the truth of time k dt (base: :meth:`record_from`, 0
        unless a long run records in chunks). Call inside ``with attached(plant):``.
        Returns a status code (OK = 0); after a divergence nothing more is recorded.
        """
        if self.record is not rec:
            self.record = self._args[_REC] = rec
            publish(self)
        mujoco.mj_step(self.model, self.data, steps)
        return self.finalize()

    def step(self, rec: np.ndarray) -> int:
        """One physics step: ``advance(rec, 1)``."""
        return self.advance(rec, 1)

    def finalize(self) -> int:
        """Complete the row of the last step (the next step's callback would otherwise)."""
        return finalize_last(self._state, self._sensordata, self._qvel, self.idx, self.act, self.row,
                             self.record, self.dt)

    def record_from(self, step: int) -> None:
        """Store the truth of ``step`` in row 0 of the record from now on (the next chunk of
        a run recorded in chunks; the rows before ``step`` must be stored already)."""
        self._state[S_REC_BASE] = float(step)

    @property
    def rows_recorded(self) -> int:
        """How many truth rows (steps 0, 1, ...) are stored."""
        return int(self._state[S_K_FINAL]) + 1

    @property
    def last_step(self) -> int:
        """The step whose forces were computed last (the failing one after a divergence)."""
        return int(self._state[S_K_ROW])
