"""Coordination of the per-wheel traction and ABS controllers: the yaw moment their limits add.

Each wheel's slip controller limits its own torque. On a split-mu road that leaves full
torque on the grippy side and little on the slippery side: a yaw moment the driver (or the
yaw controller upstream) did not ask for. Seed 002 section 4: "a traction controller will need
to do all of the above while ensuring that the combined torque to all the driven wheels does
not lead to vehicle instability."

The check: the torques entering the traction stage carry the yaw moment the layers above
intended (zero from the pass-through, the yaw controller's Mz as the allocation realised it);
the limited torques may differ from it by at most ``limit`` [N m]. Beyond that the wheels on
the side that adds the excess are scaled down together (never up: raising a limited wheel
would spin it) until the excess equals the limit. It is the motor-torque form of the "yaw
moment build-up delay" ABS units apply with select-low: the car gives up a little
acceleration or deceleration on the grippy side and keeps its heading.

Yaw moment of longitudinal wheel forces about the CG (body frame, y left): Mz = -sum y_i T_i / r_i
(steer angles neglected: a check, not an allocation).
"""

from __future__ import annotations

import math

import numpy as np


def yaw_moment(torque, wheel_y, radius) -> float:
    """Mz [N m] of wheel torques (4,) [N m] acting as forces T / r at lateral positions y [m]."""
    return -sum(y * q / r for y, q, r in zip(wheel_y, torque, radius))


def yaw_moment_scale(intended, limited, wheel_y, radius, limit: float) -> np.ndarray:
    """Per-wheel factors k (4,) in [0, 1] for the ``limited`` torques [N m] so that their yaw
    moment differs from that of the ``intended`` ones by at most ``limit`` [N m] (module notes).
    Torques are total wheel torques (motor minus friction brake): scale both by k. Sequences of
    four floats (lists or arrays): it runs at 1 kHz, where four floats cost less than ufuncs."""
    contribution = [-y * q / r for y, q, r in zip(wheel_y, limited, radius)]
    excess = sum(contribution) - yaw_moment(intended, wheel_y, radius)
    k = np.ones(4)
    if not math.isfinite(limit) or abs(excess) <= limit:
        return k
    side = [c != 0.0 and (c > 0.0) == (excess > 0.0) for c in contribution]   # the wheels that add the excess
    adding = sum(c for c, s in zip(contribution, side) if s)
    if adding == 0.0:
        return k
    factor = min(max(1.0 - (abs(excess) - limit) / abs(adding), 0.0), 1.0)
    k[np.array(side)] = factor
    return k
