"""Seed 003's super-twisting law with a disturbance observer (eqs 28-40) on eq 28 itself.

References and tolerances:

* eq 30's condition: beta1 = 2 fails whatever beta2; at beta1 = 3 the threshold on beta2 is
  (27 + 4 L^2) / 12 exactly;
* ds/dt = a1(t) + b1 u1 with a1 = A sin(w t) (A 2 rad/s^2, w 3 rad/s) simulated at 1 ms:
  from s0 = 0.3 rad/s the super-twisting law with the DOB keeps |s| < 5e-3 after 1 s (the
  discrete algorithm's band at a 10 ms period; measured 2.7e-3); its control's total
  variation per second (the chattering index) is at most a tenth of seed 003's first-order
  law's (eq 20, eps1 covering the same disturbance; measured 0.05); the DOB's estimate tracks
  a1 to 20 % of A after 1 s (a first-order observer at l = 20 1/s lags a 3 rad/s disturbance by
  atan(3 / 20): measured 15 %).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.yaw.sosmc import DisturbanceObserver, SuperTwisting, gains_converge

IZ = 3408.1
B1 = 1.0 / IZ
A, W = 2.0, 3.0           # the disturbance a1 = A sin(W t) [rad/s^2]
PERIOD, DT = 0.01, 0.001


def test_eq_30s_condition():
    assert not gains_converge(2.0, 1e9, 1.0)
    bound = 1.5
    threshold = (27.0 + 4.0 * bound ** 2) / 12.0
    assert not gains_converge(3.0, threshold, bound)
    assert gains_converge(3.0, threshold * (1 + 1e-9), bound)


def _run(law: str, seconds: float = 3.0):
    st, dob = SuperTwisting(beta1=6.0, beta2=20.0), DisturbanceObserver(gain=20.0)
    s, u, trace = 0.3, 0.0, []
    for k in range(int(seconds / DT)):
        t = k * DT
        if k % round(PERIOD / DT) == 0:            # the controller at its period, held between
            if law == "sosmc":
                a1_hat = dob.estimate(s)
                u = st.control(s, a1_hat, B1, PERIOD)
            else:                                  # eq 20: eps1 > A covers the disturbance
                a1_hat = math.nan
                u = (-(1.5 * A) * np.sign(s) - 5.0 * s) / B1
            trace.append((t, s, u, a1_hat, A * math.sin(W * t)))
        if law == "sosmc":
            dob.advance(s, B1, u, DT)
        s += DT * (A * math.sin(W * t) + B1 * u)
    return np.array(trace)


def test_super_twisting_with_the_observer_converges_and_chatters_far_less():
    st, fo = _run("sosmc"), _run("fosmc")
    t = st[:, 0]
    late = t >= 1.0
    assert np.max(np.abs(st[late, 1])) < 5e-3
    np.testing.assert_allclose(st[late, 3], st[late, 4], atol=0.2 * A)
    chatter = lambda tr: np.sum(np.abs(np.diff(tr[tr[:, 0] >= 1.0, 2]))) / 2.0
    assert chatter(st) <= 0.1 * chatter(fo)
    assert np.max(np.abs(fo[fo[:, 0] >= 1.0, 1])) < 0.05          # the first-order law holds s too
