"""Packed layouts the plant kernel shares with the :class:`~vehsim.plant.Plant`: the integer
index vector, the float parameter vector, the row and scratch slots, the actuator state rows,
and the divergence status codes."""

from __future__ import annotations

from vehsim import channels as ch

# ---- packed integer index vector ----------------------------------------------------------
I_CHASSIS = 0
I_WHEEL = 1        # 4 wheel body ids
I_SPIN_DOF = 5     # 4
I_SUSP_QPOS = 9    # 4
I_STEER_QPOS = 13  # 4 (-1: not steered)
I_STEER_EQ = 17    # 4 (-1: not steered)
I_CG_ACC = 21
I_IMU_ACC = 22
I_IMU_GYRO = 23
I_KNUCKLE = 24     # 4 knuckle body ids (steered, not spinning: the wheel carrier)
I_CLOCK = 28       # sensordata address of the simulation time
N_IDX = 29

# ---- packed float parameter vector --------------------------------------------------------
F_MU_TEST = 0       # friction of the tyre's test surface (LMUX/LMUY scale = mu_road / mu_test)
F_USE_MODE = 1      # MFeval useMode of the plant's tyre evaluation
F_AERO_K = 2        # 0.5 rho Cd A [kg/m]
F_AERO_H = 3        # drag line above the CG [m]
F_VXLOW = 4         # MF low-speed threshold [m/s]
F_PRESSURE = 5      # inflation pressure [Pa], <= 0: the file's INFLPRES
F_DT = 6            # physics step [s]
F_BRAKE_A = 7       # brake-pressure lag factor 1 - exp(-dt / tau)
F_MIRROR = 8        # 4 slots: +1 where the wheel is on the tyre file's side (TYRESIDE), -1 mirrored
F_CAMBER = 12       # 1: the tyre model sees the wheel's inclination; 0: zero (planar-model comparisons)
F_SPRUNG_COM = 13   # 3 slots: chassis COM in the chassis frame [m] (aero lever)
F_SPIN_FILTER = 16  # 1 - exp(-dt / tau) of the spin-acceleration low-pass (tau = SPIN_FILTER_TAU)
F_TYRE_MODEL = 17   # one of TYRE_MODELS (index)
F_N_TSTATE = 18     # dynamic tyre state size per wheel
F_QSY1 = 19         # rolling-resistance coefficient of the .tir (friction-only tyre models)
N_FPAR = 20

# Indices into vehsim.tyre.models.TYRE_MODELS.
TM_MF, TM_MF_TRANSIENT, TM_DAHL, TM_LUGRE, TM_LUGRE_DIST = range(5)
SPIN_FILTER_TAU = 0.01  # s: well above the step, well below the car's own dynamics

N_TRUTH = ch.N_TRUTH
# Extra slots after the truth channels in the row (kernel scratch, not recorded):
R_CLEARANCE = N_TRUTH      # CG height above the road [m]
R_GRAVITY_X = N_TRUTH + 1  # chassis-frame x, y components of the world z axis (R[2, 0:2])
R_GRAVITY_Y = N_TRUTH + 2
R_SPIN_PREV = N_TRUTH + 3  # 4 slots: spin joint rates of the previous step [rad/s] (NaN: none)
R_SPIN_ACC = N_TRUTH + 7   # 4 slots: low-passed spin accelerations [rad/s^2]
N_ROW = N_TRUTH + 11

# Scratch layout: [row (N_ROW) | MF outputs (N_OUT) | dynamic-tyre outputs (N_DYN_OUT) |
#                  state (N_STATE)]
S_K_ROW, S_K_FINAL, S_STATUS = 0, 1, 2  # step of the row in progress, last stored row, status
S_REC_BASE = 3      # step stored in row 0 of the record (a long run records in chunks)
N_STATE = 4

# ---- rows of the actuator state array (rows x 4 wheels) -------------------------------------
A_TORQUE = 0        # motor torque state at the wheel [N m] (before the fault factor)
A_TORQUE_RATE = 1   # its derivative (second-order lag) [N m/s]
A_PRESSURE = 2      # brake pressure [bar]
A_STEER = 3         # steering servo angle [rad]
A_TORQUE_CMD = 4    # commanded torque [N m]
A_PRESSURE_CMD = 5  # commanded pressure [bar]
A_STEER_CMD = 6     # commanded steer angle [rad]
A_ETA = 7           # fault factor
A_DRIVEN = 8        # 1.0 where a motor drives the wheel (parameter)
A_BRAKE_GAIN = 9    # N m/bar (parameter)
A_STEER_MAX = 10    # rad (parameter)
A_STEER_RATE = 11   # rad/s (parameter)
A_TARGET = 12       # motor torque target after the envelope [N m] (scratch)
N_ACT = 13

# Divergence status codes (finalize_row, step_kernel).
OK, NOT_FINITE, RUNAWAY, ROLLOVER, BODY_ON_GROUND, BAD_QACC = 0, 1, 2, 3, 4, 5
STATUS_TEXT = {NOT_FINITE: "state is not finite (NaN or Inf)",
               BAD_QACC: ("acceleration not finite or huge (MuJoCo mjWARN_BADQACC reset the state): "
                          "the forces or the state diverged"),
               RUNAWAY: "speed above 150 m/s",
               ROLLOVER: "vehicle rolled or pitched over (|roll| or |pitch| > 1.2 rad)",
               BODY_ON_GROUND: "vehicle CG below 0.05 m above the road"}
