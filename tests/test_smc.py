"""The conventional sliding-mode AFS + TV yaw controller (controllers/yaw/smc.py), seed 000's
baseline, on the model it is designed on and in one closed-loop run.

References and tolerances (each test says its own):

* (a) the linear two-degree-of-freedom model of the ECU's calibration (BicycleModel, eqs 33-37)
  at 20 m/s, integrated exactly over each 10 ms ECU period (zero-order hold, matrix
  exponential) with the law in the loop: the sliding variable reaches the quasi-sliding band
  |s| <= k T of the discrete sgn law at the reaching time of ds/dt = -eta s - k sgn(s),
  t_r = ln(1 + eta |s0| / k) / eta, within two periods, and stays in it; the yaw rate then
  tracks a step reference to 5 % of its size; a matched yaw-moment disturbance below Iz k is
  rejected by the switching term and is not without it.
* (b) sign conventions on a synthetic sensor frame of a steady turn above the friction-bounded
  reference: negative yaw moment and negative additional steer; the mirror turn gives the
  exact opposite.
* (c) with a boundary layer the output is Lipschitz in s; without, it jumps by 2 Iz k.
* (d) the DLC at 72 km/h on mu 0.5 with the controller vs uncontrolled (seed 1, production
  sensors, the stack's one tuning): stated improvements with a measured margin, and the
  chattering index of the torque commands reported, with and without a boundary layer.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.linalg import expm

from conftest import SCENARIOS, plugin_context
from controllers.common.bicycle import BicycleModel
from controllers.common.reference import YawReference
from controllers.yaw.smc import (SlidingModeAfsTv, SmcGains, SmcOptions, reaching_time, sliding_surface,
                                 smc_law)
from vehsim.ecu_api import DriverDemand, Inputs, SensorFrame

T, VX = 0.01, 20.0                                    # ECU period [s], speed [m/s]
GAINS = SmcGains(reaching=10.0, switching=0.5, sideslip_weight=1.0, boundary_layer=0.0, steer_share=0.5,
                 steer_limit=math.radians(3.0), moment_limit=3000.0)   # the stack's tuning


@pytest.fixture(scope="module")
def model():
    return BicycleModel.from_calibration(plugin_context().calibration)


# ---- (a) the law on the linear 2-DOF model ------------------------------------------------

def _zoh(p: BicycleModel, vx: float):
    """Exact discretisation over T of d[vy, r]/dt = A x + B delta + [0, 1/Iz] dM."""
    a, b = p.state_matrices(vx)
    m = np.zeros((4, 4))
    m[:2, :2], m[:2, 2:] = a, np.column_stack([b, [0.0, 1.0 / p.yaw_inertia]])
    e = expm(m * T)
    return e[:2, :2], e[:2, 2:]


def _closed_loop(law_model, gains, plant=None, delta=math.radians(1.0), seconds=1.5, disturbance=0.0):
    """(t, s, e_r, beta) per ECU period from straight running: the driver steps to ``delta``
    [rad] at t = 0 (a step in r*); ``disturbance`` [N m]: an unknown yaw moment on the plant."""
    ad, bd = _zoh(plant or law_model, VX)
    r_ref = float(YawReference.from_bicycle(law_model)(delta, VX, 1.0))
    x, rows = np.zeros(2), []
    for k in range(int(round(seconds / T))):
        beta, r = x[0] / VX, x[1]
        out = smc_law(beta, r, delta, VX, (0.0, r_ref), (0.0, 0.0), law_model, gains)
        rows.append((k * T, out.surface, r - r_ref, beta))
        x = ad @ x + bd @ np.array([delta + out.steer_add, out.yaw_moment + disturbance])
    return np.array(rows), r_ref


def test_the_surface_is_reached_in_finite_time_and_the_yaw_rate_tracks(model):
    """Reference: the reaching law's t_r (0.111 s here from s0 = -r* = -0.102 rad/s) and the
    discrete sgn law's band k T = 0.005 rad/s. Tolerances: |s| > k T until t_r - 2T, |s| <= k T
    from t_r + 2T on (measured: first inside at 0.110 s, then max |s| 0.0027 rad/s); from 0.5 s
    on |r - r*| <= 5 % of r* (measured 3.2 %: the band plus lambda |beta|, beta -0.05 deg)."""
    rows, r_ref = _closed_loop(model, GAINS)
    t, s, e_r = rows[:, 0], rows[:, 1], rows[:, 2]
    band = GAINS.switching * T
    t_r = reaching_time(s[0], GAINS.reaching, GAINS.switching)
    assert 0.1 < t_r < 0.12
    assert np.all(np.abs(s[t < t_r - 2 * T]) > band)
    assert np.all(np.abs(s[t >= t_r + 2 * T]) <= band)
    assert np.max(np.abs(e_r[t >= 0.5])) <= 0.05 * r_ref


def test_the_switching_term_rejects_a_matched_disturbance(model):
    """A constant unknown yaw moment of 400 N m (0.26 rad/s^2, below k = 0.5 rad/s^2) on a plant
    with 20 % softer tyres than the law's model. Reference: with the switching term the surface
    is still held in the quasi-sliding band (from 0.5 s on); with k = 0 the proportional reaching
    term alone leaves s near d / (Iz eta) = 0.026 rad/s plus the tyres' share. Tolerance: with k,
    max |s| <= 1.5 k T (measured 1.13 k T: the mismatch widens the band of the discrete switch);
    without, mean |s| > 4 k T (measured 0.039 rad/s, 7.8 k T)."""
    soft = replace(model, c_front=0.8 * model.c_front, c_rear=0.8 * model.c_rear)
    held, _ = _closed_loop(model, GAINS, plant=soft, disturbance=400.0)
    free, _ = _closed_loop(model, replace(GAINS, switching=0.0), plant=soft, disturbance=400.0)
    late = held[:, 0] >= 0.5
    assert np.max(np.abs(held[late, 1])) <= 1.5 * GAINS.switching * T
    assert np.mean(np.abs(free[late, 1])) > 4 * GAINS.switching * T


# ---- (b) sign conventions on a synthetic frame -----------------------------------------------

def _frame(yaw_rate: float, swa: float) -> SensorFrame:
    return SensorFrame(t=1.0, accel=np.array([0.0, VX * yaw_rate, 9.81]), gyro=np.array([0.0, 0.0, yaw_rate]),
                       wheel_speed=np.full(4, VX / 0.325), wheel_accel=np.zeros(4), steer=np.zeros(4),
                       steering_wheel_angle=swa, motor_torque=np.zeros(4), brake_pressure=np.zeros(4))


def _controller_output(beta: float, yaw_rate: float, swa: float, road_mu: float):
    ctx = plugin_context(road_mu=road_mu)
    layer = SlidingModeAfsTv(SmcOptions())
    layer.reset(ctx)
    driver = DriverDemand(steering_wheel_angle=swa, torque=200.0)
    return layer.update(1.0, _frame(yaw_rate, swa), Inputs(np.array([VX, beta]), {"vx": 0, "beta": 1}), driver, driver)


def test_yaw_rate_above_the_reference_gives_negative_moment_and_steer(model):
    """Reference: a steady left turn of the linear model (its r and beta at the driver's steer,
    so the model's own drift is zero) at 1.1 x the eq 31 bound 0.85 mu g / vx on mu 0.5: the
    car turns more than the road allows. Expected: mz < 0 (clockwise) and steer_add < 0 (less
    steer), r* at the bound; the mirrored turn gives exactly the negated outputs (odd law)."""
    bound = 0.85 * 0.5 * 9.81 / VX
    delta = 1.1 * bound / model.yaw_rate_gain(VX)
    a, b = model.state_matrices(VX)
    vy, r = -np.linalg.solve(a, b * delta)
    assert r == pytest.approx(1.1 * bound)
    swa = delta * plugin_context().vehicle.steering.ratio
    out, log = _controller_output(vy / VX, r, swa, road_mu=0.5)
    assert log["yaw_rate_ref"] == pytest.approx(bound)
    assert log["surface"] > 0.0
    assert out.mz < 0.0 and log["steer_add"] < 0.0
    assert out.steer_front == pytest.approx(delta + log["steer_add"])
    mirror, mlog = _controller_output(-vy / VX, -r, -swa, road_mu=0.5)
    assert mirror.mz == pytest.approx(-out.mz, rel=1e-12)
    assert mlog["steer_add"] == pytest.approx(-log["steer_add"], rel=1e-12)
    assert out.fx == pytest.approx(200.0 / 0.325) and out.steer_rear == 0.0


def test_an_oversteering_turn_raises_the_surface():
    """The sign of lambda: in a left turn at r = r* with the velocity right of the heading
    (beta < 0, the rear sliding out), s = e_r - lambda e_beta > 0, so the law turns the car to
    the right, as for a yaw rate above r*; the mirror turn gives s < 0."""
    ref = (0.0, 0.2)
    assert sliding_surface(-math.radians(2.0), 0.2, ref, 1.0) == pytest.approx(math.radians(2.0))
    assert sliding_surface(math.radians(2.0), -0.2, (0.0, -0.2), 1.0) == pytest.approx(-math.radians(2.0))


def test_below_min_speed_the_driver_demand_passes():
    """Below min_speed (5 m/s) the layer is the driver's chassis demand: no moment, no steer."""
    ctx = plugin_context(road_mu=0.5)
    layer = SlidingModeAfsTv(SmcOptions())
    layer.reset(ctx)
    driver = DriverDemand(steering_wheel_angle=0.3, torque=100.0)
    out, log = layer.update(0.0, _frame(0.2, 0.3), Inputs(np.array([4.0, 0.01]), {"vx": 0, "beta": 1}), driver, driver)
    assert out.mz == 0.0 and out.steer_front == pytest.approx(0.3 / ctx.vehicle.steering.ratio)
    assert log["active"] == 0.0


# ---- (c) the boundary layer makes the law continuous -------------------------------------------

def _sweep(model, gains, half_width=0.01, n=2000):
    """Outputs over yaw rates that take s through 0 (beta = 0, straight, r* = 0)."""
    rs = np.linspace(-half_width, half_width, n)
    outs = [smc_law(0.0, r, 0.0, VX, (0.0, 0.0), (0.0, 0.0), model, gains) for r in rs]
    return rs, np.array([o.surface for o in outs]), np.array([o.corrective for o in outs]), \
        np.array([[o.steer_add, o.yaw_moment] for o in outs])


def test_boundary_layer_makes_the_output_continuous(model):
    """Reference: sat(s / phi) is Lipschitz with constant 1 / phi, so the corrective moment u
    changes by at most Iz (eta + k / phi + |d sdot_0 / d r|) |ds| between neighbouring points
    (|d sdot_0/dr| <= 20 1/s here, the model's yaw damping at 20 m/s); without a boundary layer
    u jumps by 2 Iz k (1537 N m) where s changes sign. Tolerances: the Lipschitz bound with
    phi = 0.02 rad/s; the jump to 1 % of 2 Iz k."""
    smooth = replace(GAINS, boundary_layer=0.02)
    rs, s, u, out = _sweep(model, smooth)
    ds = np.abs(np.diff(s))
    lipschitz = model.yaw_inertia * (smooth.reaching + smooth.switching / smooth.boundary_layer + 20.0)
    assert np.all(np.abs(np.diff(u)) <= lipschitz * ds + 1e-9)
    assert np.max(np.abs(np.diff(out, axis=0))) < 0.01 * np.max(np.abs(out))   # both actuators too
    _, s0, u0, _ = _sweep(model, GAINS)
    k = np.flatnonzero(np.diff(np.sign(s0)) != 0)
    assert k.size >= 1
    jump = np.max(np.abs(np.diff(u0)))
    assert jump == pytest.approx(2 * model.yaw_inertia * GAINS.switching, rel=0.01)


# ---- (d) end to end: DLC 72 km/h on mu 0.5 -----------------------------------------------

@pytest.fixture(scope="module")
def dlc_runs():
    """The uncontrolled DLC, the SMC (sgn) and the SMC with a 0.02 rad/s boundary layer. The
    sideslip EKF runs its single-track model here (the bundled stack's planar model costs 3 x
    more per update; the law is what is tested)."""
    import vehsim

    runs = {}
    single_track = {"estimators[1].options.model": "single_track"}
    for key, name, extra in (("off", "dlc_72_mu0p5.toml", {}), ("smc", "dlc_72_mu0p5_smc.toml", single_track),
                             ("smooth", "dlc_72_mu0p5_smc.toml",
                              {"controllers[0].options.boundary_layer": 0.02, **single_track})):
        sc = vehsim.load_scenario(SCENARIOS / name, **{"output.rrd": False}, **extra)
        res = vehsim.run(sc)
        assert res.ok, res.failure
        m = {k: v["value"] for k, v in res.metrics["metrics"].items()}
        # the metrics' reference is eq 31 at the driver's road-wheel angle (not the AFS's)
        m["yaw_error_rms_driver"] = m["yaw_rate_error_rms"]
        m["chattering_torque"] = float(np.mean([m[f"chattering_cmd_torque_{w}"] for w in ("fl", "fr", "rl", "rr")]))
        runs[key] = m
    return runs


def test_smc_improves_the_dlc_72_on_mu_0p5(dlc_runs):
    """Seed 000 section 4.5: the SMC "kept the vehicle stable". Stated improvement over the
    uncontrolled car, truth channels, seed 1: peak sideslip at most 0.7 x (measured 0.0073 vs
    0.0152 rad, 0.48 x) and the yaw-rate error RMS against the driver's eq 31 reference at most
    0.4 x (measured 0.0069 vs 0.0312 rad/s, 0.22 x); the course still passed without cone hits
    (path deviation measured 0.32 vs 0.27 m: the yaw capped at 0.85 mu g / vx costs a little
    path). Chattering of the torque commands (vehsim.metrics.chattering_index, mean of the
    four): measured about 2300 N m/s with sgn vs 92 uncontrolled, the seed's "noticeable
    chattering"; a 0.02 rad/s boundary layer cuts it to under half (measured 630 N m/s) at
    the same tracking."""
    off, smc, smooth = dlc_runs["off"], dlc_runs["smc"], dlc_runs["smooth"]
    print(f"\npeak sideslip [rad]: uncontrolled {off['peak_sideslip']:.4f}, SMC {smc['peak_sideslip']:.4f}, "
          f"SMC phi 0.02 {smooth['peak_sideslip']:.4f}")
    print(f"yaw-rate error RMS vs the driver's r* [rad/s]: {off['yaw_error_rms_driver']:.4f}, "
          f"{smc['yaw_error_rms_driver']:.4f}, {smooth['yaw_error_rms_driver']:.4f}")
    print(f"chattering index of the torque commands [N m/s]: {off['chattering_torque']:.0f}, "
          f"{smc['chattering_torque']:.0f}, {smooth['chattering_torque']:.0f}")
    print(f"SMC compute per update [us]: {smc['ecu_smc_compute_us_mean']:.0f}")
    assert smc["peak_sideslip"] <= 0.7 * off["peak_sideslip"]
    assert smc["yaw_error_rms_driver"] <= 0.4 * off["yaw_error_rms_driver"]
    assert smc["cone_hits"] == 0 and smc["track_passed"] == 1.0
    assert smc["chattering_torque"] > 10 * off["chattering_torque"]          # the sgn law chatters
    assert smooth["chattering_torque"] < 0.5 * smc["chattering_torque"]       # the boundary layer fixes it
    assert smooth["yaw_error_rms_driver"] <= 0.4 * off["yaw_error_rms_driver"]
