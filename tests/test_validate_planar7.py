"""Validation: MuJoCo 14-DOF (stiff suspension, no camber) vs the independent 7-DOF planar model.

Reference: vehsim.reference.planar7 (seed 000 eqs 1-5, 9; same seed000_ev data and MF tyres;
eq 5's load transfer completed with the drag line's pitch moment, the wheels' spin angular
momentum and the roll on the tyres, the lateral transfer split by the car's roll-stiffness
distribution), integrated with solve_ivp. Tolerance (issue 4, check 1): yaw rate, ay, sideslip,
speed within 5 % NRMS (RMS difference / peak |reference|); in the step steer's steady state
(t = 5.5 s) the four wheel loads within 5 N of the plant's (55 N without these completions).
Shortened: the step steer at 108 km/h on mu 0.5 and the accelerate-then-brake on high mu; the
full set runs under ``vehsim validate``.
"""

from __future__ import annotations

import numpy as np
import pytest

from vehsim.validate.planar7_check import compare_planar7


@pytest.mark.parametrize("name", ["step_steer_108_mu0p5", "accel_brake_high_mu"])
def test_14dof_stiff_matches_7dof(name):
    err, sc, res, ref, sel = compare_planar7(name, stiff=True)
    for signal, value in err.items():
        if signal == "beta_cg":
            continue
        assert value <= 0.05, (signal, value)
    if name == "step_steer_108_mu0p5":
        # The quasi-static wheel loads of the 7-DOF against the plant's in the steady state
        # (ay 3.75 m/s^2, 100 km/h): the load model, not only its effect on the motion.
        k = int(np.argmin(np.abs(res["t"] - 5.5)))
        for w in ("fl", "fr", "rl", "rr"):
            assert abs(res[f"fz_{w}"][k] - ref[f"fz_{w}"][k]) < 5.0, (w, res[f"fz_{w}"][k], ref[f"fz_{w}"][k])


def test_7dof_sees_a_different_car():
    """The comparison can fail: a 7-DOF model with 20 % more yaw inertia is beyond 5 % NRMS."""
    from vehsim.reference import planar7
    orig = planar7.Planar7Params.from_vehicle

    def heavier(v, **kw):
        return orig(v, **kw).__class__(**{**orig(v, **kw).__dict__, "yaw_inertia": 1.8 * v.mass.yaw_inertia})
    planar7.Planar7Params.from_vehicle = classmethod(lambda cls, v, **kw: heavier(v, **kw))
    try:
        err, *_ = compare_planar7("step_steer_108_mu0p5", stiff=True)
    finally:
        planar7.Planar7Params.from_vehicle = orig
    assert max(err["yaw_rate"], err["ay"], err["beta"]) > 0.05


def test_steer_rate_of_a_staircase_is_its_slope():
    """The 7-DOF's gyroscopic term needs the steer rate; a recorded ECU steer is a staircase
    (10 ms holds at 1 kHz). Its smoothed rate must be the ramp's slope (0.15 rad/s) within 1 %
    away from the ends, not a train of 0.75 rad/s spikes as the raw derivative is."""
    import numpy as np

    from vehsim.reference.planar7 import _smoothed_rate

    ts = np.arange(0.0, 2.0, 1e-3)
    staircase = 0.15 * 0.01 * (np.arange(ts.size) // 10)   # held for 10 samples each
    raw = np.gradient(staircase, ts)
    rate = _smoothed_rate(ts, staircase)
    inner = (ts > 0.1) & (ts < 1.9)
    assert raw[inner].max() > 0.7
    assert np.allclose(rate[inner], 0.15, rtol=0.01)
