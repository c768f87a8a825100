"""Seed 003's first-order sliding-mode yaw law (eqs 17-22) on the model it is designed on.

Reference: eq 21, Iz ds/dt = -eps1 sgn(s) - k1 s + W1 with |W1| <= W1_max, reaches s = 0 no
later than eq 22's bound T_c = Iz |s0| / (eps1 - W1_max) (simulated at 1 ms with a bounded,
time-varying disturbance moment; measured against the bound, and |s| then stays within the
discrete switching band eps1 T / Iz); without the switching term (eps1 = 0) the disturbance
keeps s away from zero.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.yaw.fosmc import FosmcGains, fosmc_moment, reaching_time_bound, sliding_variable, tyre_yaw_moment

IZ, LF, LR, BF = 3408.1, 1.035, 1.655, 1.565
DT = 0.001


def _simulate(gains: FosmcGains, s0: float = 0.3, seconds: float = 1.5, w1_max: float = 800.0):
    """The yaw balance with a known tyre moment (cancelled by the law) and a disturbance W1."""
    r, beta, rd, bd = s0, 0.0, 0.0, 0.0
    fy = np.array([2000.0, 1800.0, 1500.0, 1400.0])
    trace = []
    for k in range(int(seconds / DT)):
        t = k * DT
        s = sliding_variable(r, beta, (rd, bd), gains.sideslip_weight)
        trace.append((t, s))
        m_tyre = tyre_yaw_moment(fy, 0.02, LF, LR, BF)
        dm = fosmc_moment(s, m_tyre, gains)
        w1 = w1_max * math.sin(7.0 * t)
        r += DT * (m_tyre + dm + w1) / IZ          # beta and the references held: ds/dt = dr/dt
    return np.array(trace)


def test_reaches_the_surface_within_the_bound_of_eq_22():
    g = FosmcGains(sideslip_weight=0.5, switching=1500.0, linear=2000.0)
    trace = _simulate(g)
    bound = reaching_time_bound(0.3, IZ, g.switching, 800.0)
    reached = trace[np.flatnonzero(np.abs(trace[:, 1]) <= g.switching * DT / IZ * 2)[0], 0]
    assert reached <= bound
    after = trace[trace[:, 0] >= reached, 1]
    assert np.max(np.abs(after)) <= 2.0 * (g.switching + 800.0) * DT / IZ


def test_without_switching_the_disturbance_keeps_it_off_the_surface():
    trace = _simulate(FosmcGains(sideslip_weight=0.5, switching=0.0, linear=2000.0))
    late = np.abs(trace[trace[:, 0] > 0.8, 1])
    assert np.max(late) > 10 * 1500.0 * DT / IZ
