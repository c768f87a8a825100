"""Seed 000's 4WS feed-forward (eq 38): the zero-sideslip rear-steer gain K_vw(vx).

Reference: the steady state of eqs 33-37 written here in the seed's own sign convention
(alpha = beta + l gamma / vx - delta, F = K alpha with K = -C < 0, cos delta = 1), solved
numerically for beta at a given front and rear steer, and the gain that zeroes it found by
root finding; tolerance 1e-9 relative. Also: -lr / lf at standstill, a sign change at the
closed-form speed, opposite phase below it and same phase above (the seed's description).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from controllers.common.bicycle import BicycleModel

CAR = BicycleModel(mass=1412.0, yaw_inertia=1536.7, lf=1.015, lr=1.895, c_front=2 * 55e3, c_rear=2 * 60e3)


def _steady_sideslip(p: BicycleModel, vx: float, delta_f: float, delta_r: float) -> float:
    """beta of the steady state of eqs 33-37 (the seed's convention, no torque vectoring)."""
    kf, kr = -p.c_front, -p.c_rear
    # 0 = Fyf + Fyr - m vx gamma ;  0 = lf Fyf - lr Fyr  with Fy = K (beta + l gamma / vx - delta)
    a = np.array([[kf + kr, (kf * p.lf - kr * p.lr) / vx - p.mass * vx],
                  [p.lf * kf - p.lr * kr, (p.lf ** 2 * kf + p.lr ** 2 * kr) / vx]])
    rhs = np.array([kf * delta_f + kr * delta_r, p.lf * kf * delta_f - p.lr * kr * delta_r])
    beta, _ = np.linalg.solve(a, rhs)
    return beta


@pytest.mark.parametrize("vx", [5.0, 12.0, 20.0, 30.0, 40.0])
def test_the_gain_zeroes_the_steady_sideslip(vx):
    k = brentq(lambda g: _steady_sideslip(CAR, vx, 0.02, g * 0.02), -2.0, 2.0, xtol=1e-14)
    assert CAR.zero_sideslip_rear_steer_gain(vx) == pytest.approx(k, rel=1e-9)


def test_opposite_phase_at_low_speed_same_phase_at_high_speed():
    v0 = CAR.rear_steer_sign_change_speed
    assert CAR.zero_sideslip_rear_steer_gain(0.0) == pytest.approx(-CAR.lr / CAR.lf)
    assert abs(CAR.zero_sideslip_rear_steer_gain(v0)) < 1e-12
    assert CAR.zero_sideslip_rear_steer_gain(0.5 * v0) < 0.0 < CAR.zero_sideslip_rear_steer_gain(1.5 * v0)
    np.testing.assert_allclose(v0, np.sqrt(CAR.lr * (CAR.lf + CAR.lr) * CAR.c_rear / (CAR.mass * CAR.lf)))
