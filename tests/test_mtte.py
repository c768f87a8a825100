"""Maximum transmissible torque estimation (controllers/traction/mtte.py; seed 002 eqs 2.18-2.20,
section 3.3; Yin, Oh & Hori 2009).

Reference: an independent quarter-car model written here (``QuarterCar``): J omega_dot = T - r F,
M V_dot = F, F = mu Fz sin(C atan(B kappa)) (Magic-Formula-like, B 10, C 1.9: peak at slip
0.109, 34 % of the peak left at slip 1), slip kappa = (r omega - V) / max(|r omega|, |V|,
0.5 m/s), a first-order motor lag (the calibration's 10 ms) between command and wheel,
semi-implicit Euler at 0.1 ms. J, r and M are what the ECU is calibrated with (seed000_ev: J
1.2 kg m^2, the tyre's rolling radius 0.324 m, M = m / 4 = 353 kg, its equivalent mass with four
equal torques); the wheel load is Fz = 700 N, chosen so that the seed's 100 N m step slips at mu
0.3 (mu Fz r = 68 N m) and adheres at mu 1 (227 N m). The layer is driven through its update at
1 kHz with SensorFrames of the model (wheel speed, its difference quotient, the lagged motor
torque). Known answers and tolerances:

* eq 2.20 solves eq 2.19 (1e-12); in adhesion T_max = c T, c = (J + alpha M r^2) / (alpha
  (J + M r^2)) = 1.0035 for seed000_ev at alpha 0.9 (1e-4).
* adhesion (100 N m, mu 1): the demand passes bit for bit, F_d within 1 % of the model's force.
* seed 3.3.2 (100 N m step, mu 1 -> 0.3 at 2 s): the uncontrolled wheel spins (slip > 0.9 at 6 s);
  with MTTE the slip stays <= 0.35 and falls (measured: at most 0.30, 0.27 at 3 s, 0.19 at 6 s
  asserted <= 0.25, where the wheel transmits 88 % of the road's 68 N m: >= 80 %).
* far beyond the grip (400 N m on mu 0.3 from rest): the slip falls towards 1 - alpha like 1 / t
  (measured 0.41 at 4 s, 0.22 at 8 s, 0.16 at 16 s: asserted in [0.1, 0.2], where the curve
  gives 93.5 % of its peak: >= 90 %).
* known limitation: at 10 m/s the same demand arms the limit while the estimate still lags; the
  wheel re-adheres below its grip and the limit creeps by c (measured 45 -> 49 N m in 1-4 s,
  grip 68 N m: between 0.5 and 0.85 of it, rising).
* braking: exact mirror of driving at the update (random sequences, bit for bit); closed loop
  from 15 m/s with -150 N m on mu 0.3 the uncontrolled wheel locks (slip < -0.9 by 2 s), MTTE's
  stays above -0.3 over 4 s (measured -0.026).
* start-up (seed 3.3.1, 100 N m/s ramp on mu 1): naive MTTE transmits below 1 % of the road's
  227 N m after 6 s, while 600 N m are asked (exactly 0 with ideal sensors; grown from the 2 N m
  torque-sensor noise of the production preset: measured 4.5 N m at 6 s, 2 %: asserted < 3 %);
  with the gain compensation K_r = tau_f + tau_m it follows the ramp in adhesion (measured within
  1.0 N m, asserted 15) but then lets the slip run to 0.46 at 6 s (> 0.35), against 0.15 at 8 s
  with K_r = 0 (the reason for the default 0); delayed (switch-on 3 s or 5 s, the wheel
  spinning by then) the slip falls monotonically after the switch, later switch-on higher at
  every later time (seed figure 3.24); the default passes the ramp bit for bit while the tyre
  adheres (until 2.41 s) and transmits 95.6 % of the road's maximum at 8 s (>= 93 %).
* coordination on split mu (left mu 0.1, right mu 1, 150 N m each): with yaw_moment_limit 200 N m
  the yaw moment the outputs add is <= 200 N m at every update (1e-9), against ~650 N m with inf.
* options: a bad value is a ConfigError naming the field; inf is a valid yaw_moment_limit.
* full car (seed000_ev on ice, 1600 N m step from rest, production sensors with a 16384-count
  1 kHz encoder, passthrough -> mtte_traction, 3 s): measured speed 1.71 m/s against 1.44
  uncontrolled, final |slip| front 0.006 / rear 0.29-0.37 against 49-71 uncontrolled. Asserted:
  speed >= 1.1 x uncontrolled, every final |slip| <= 0.6 and fronts adhering (< 0.05).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SCENARIOS, plugin_context

import vehsim
from controllers.traction.coordination import yaw_moment
from controllers.traction.mtte import (
    MaxTransmissibleTorque,
    MtteOptions,
    adhesion_gain,
    transmissible_torque,
)
from vehsim.config import from_mapping
from vehsim.ecu_api import ActuatorCommand, ConfigError, SensorFrame

CTX = plugin_context("seed000_ev", period=0.001)
FZ = 700.0                                  # N: 100 N m slips at mu 0.3 (68 N m), adheres at mu 1 (227)
B, C = 10.0, 1.9
PEAK_SLIP = math.tan(math.pi / (2.0 * C)) / B


def curve(kappa: float) -> float:
    """The test tyre's normalised force F / (mu Fz) [-] (peak 1 at PEAK_SLIP)."""
    return math.sin(C * math.atan(B * kappa))


class QuarterCar:
    """One wheel and the mass it drives (module notes): the independent reference."""

    def __init__(self, radius: float, v0: float, fz: float = FZ):
        cal = CTX.calibration
        self.J, self.M, self.fz = cal.vehicle.wheel.spin_inertia, cal.vehicle.mass.total / 4.0, fz
        self.tau, self.r = cal.vehicle.motor.time_constant, radius
        self.V, self.w, self.T, self.F = v0, v0 / radius, 0.0, 0.0

    def slip(self) -> float:
        vw = self.r * self.w
        return (vw - self.V) / max(abs(vw), abs(self.V), 0.5)

    def step(self, command: float, mu: float, dt: float) -> None:
        self.T += (command - self.T) * (1.0 - math.exp(-dt / self.tau))
        self.F = mu * self.fz * curve(self.slip())
        self.w += dt * (self.T - self.r * self.F) / self.J
        self.V += dt * self.F / self.M


def simulate(plugin, demand, mu, duration: float, v0: float = 0.0, torque_noise: float = 0.0, seed: int = 0):
    """Four quarter cars (fl fr rl rr) driven by ``plugin`` (None: uncontrolled) at 1 kHz for
    ``duration`` [s]; ``demand(t)`` -> 4 torques [N m], ``mu(t, i)`` -> road friction. Returns
    arrays (n, 4): t, cmd (layer output), torque (at the wheel), force, slip, V; and the logs."""
    period, substeps = CTX.period, 10
    cars = [QuarterCar(r, v0) for r in CTX.calibration.tyre.rolling_radius.tolist()]
    rng = np.random.default_rng(seed)
    n = round(duration / period)
    out = {k: np.zeros((n, 4)) for k in ("cmd", "torque", "force", "slip", "V", "demand")}
    out["t"], logs = np.arange(n) * period, []
    prev = np.array([c.w for c in cars])
    for k in range(n):
        t = k * period
        speed = np.array([c.w for c in cars])
        torque = np.array([c.T for c in cars]) + (torque_noise * rng.standard_normal(4) if torque_noise else 0.0)
        frame = SensorFrame(t=t, accel=np.array([0.0, 0.0, 9.81]), gyro=np.zeros(3), wheel_speed=speed,
                            wheel_accel=(speed - prev) / period, steer=np.zeros(4), steering_wheel_angle=0.0,
                            motor_torque=torque, brake_pressure=np.zeros(4))
        prev = speed
        up = ActuatorCommand(torque=np.asarray(demand(t), float))
        cmd, log = plugin.update(t, frame, None, up, None) if plugin is not None else (up, {})
        logs.append(log)
        for _ in range(substeps):
            for i, c in enumerate(cars):
                c.step(float(cmd.torque[i]), mu(t, i), period / substeps)
        out["demand"][k], out["cmd"][k] = up.torque, cmd.torque
        out["torque"][k] = [c.T for c in cars]
        out["force"][k] = [c.F for c in cars]
        out["slip"][k] = [c.slip() for c in cars]
        out["V"][k] = [c.V for c in cars]
    out["logs"] = logs
    return out


def mtte(**options) -> MaxTransmissibleTorque:
    p = MaxTransmissibleTorque(MtteOptions(**options))
    p.reset(CTX)
    return p


def at(res, key, t, wheel=0):
    return res[key][round(t / CTX.period) - 1, wheel]


def road_max(mu: float, wheel: int = 0) -> float:
    return mu * FZ * CTX.calibration.tyre.rolling_radius[wheel]


def const(value):
    return lambda t: [value] * 4


def MU_DROP(t, i):
    return 1.0 if t < 2.0 else 0.3


# ---- equations -------------------------------------------------------------------------------

def test_eq_2_20_solves_eq_2_19_and_the_adhesion_gain():
    J, r, M = 1.2, 0.3244, 353.0
    for alpha in (0.5, 0.9, 1.0, 1.3):
        for force in (100.0, 1234.5):
            t_max = transmissible_torque(force, J, r, M, alpha)
            assert (force / M) / ((t_max - r * force) * r / J) == pytest.approx(alpha, rel=1e-12)   # eq 2.19
        torque = 321.0
        adhering = M * r * torque / (J + M * r * r)           # tyre force while r omega_dot = V_dot
        assert transmissible_torque(adhering, J, r, M, alpha) == pytest.approx(
            adhesion_gain(J, r, M, alpha) * torque, rel=1e-12)
    cal = CTX.calibration
    p = mtte(start_up="naive", filter_time_constant=0.0)         # unfiltered: one update shows eq 2.20
    frame = SensorFrame(t=0.0, accel=np.zeros(3), gyro=np.zeros(3), wheel_speed=np.full(4, 30.0),
                        wheel_accel=np.array([5.0, 40.0, -3.0, 0.0]), steer=np.zeros(4), steering_wheel_angle=0.0,
                        motor_torque=np.full(4, 200.0), brake_pressure=np.zeros(4))
    _, log = p.update(0.0, frame, None, ActuatorCommand(torque=np.full(4, 300.0)), None)
    expected = [transmissible_torque(f, cal.vehicle.wheel.spin_inertia, r, cal.vehicle.mass.total / 4.0, 0.9)
                for f, r in zip(log["friction_force"], cal.tyre.rolling_radius)]
    np.testing.assert_allclose(log["torque_limit"], expected, rtol=1e-12)
    np.testing.assert_allclose(log["friction_force"] * cal.tyre.rolling_radius, 200.0 - 1.2 * frame.wheel_accel,
                               rtol=1e-12)                                                   # eq 2.18
    c = adhesion_gain(cal.vehicle.wheel.spin_inertia, float(cal.tyre.rolling_radius[0]),
                      cal.vehicle.mass.total / 4.0, 0.9)
    assert c == pytest.approx(1.0035, abs=1e-4)


# ---- closed loop on the quarter car --------------------------------------------------------------

def test_in_adhesion_the_demand_passes_and_the_force_estimate_holds():
    res = simulate(mtte(), const(100.0), lambda t, i: 1.0, 2.0)
    np.testing.assert_array_equal(res["cmd"], res["demand"])
    forces = np.array([log["friction_force"] for log in res["logs"]])
    np.testing.assert_allclose(forces[500:], res["force"][500:], rtol=0.01)
    assert not any(log["armed"].any() for log in res["logs"])


def test_the_seed_mu_drop_bounds_the_slip():
    free = simulate(None, const(100.0), MU_DROP, 6.0)
    res = simulate(mtte(), const(100.0), MU_DROP, 6.0)
    assert at(free, "slip", 6.0) > 0.9
    slip = res["slip"][:, 0]
    assert slip[:2000].max() < 0.03                                   # adhering before the drop
    assert slip[2500:].max() <= 0.35, slip[2500:].max()
    assert at(res, "slip", 6.0) <= 0.25 and at(res, "slip", 6.0) < at(res, "slip", 3.0)
    assert at(res, "force", 6.0) * CTX.calibration.tyre.rolling_radius[0] >= 0.8 * road_max(0.3)


def test_far_beyond_the_grip_the_slip_falls_to_the_peak_region():
    res = simulate(mtte(), const(400.0), lambda t, i: 0.3, 16.0)
    slip = res["slip"][:, 0]
    assert at(res, "slip", 4.0) > at(res, "slip", 8.0) > at(res, "slip", 16.0)
    assert 0.1 <= at(res, "slip", 16.0) <= 0.2, at(res, "slip", 16.0)
    assert curve(slip[-1]) >= 0.9


def test_known_limitation_a_wheel_re_adhering_while_armed_creeps():
    res = simulate(mtte(), const(400.0), lambda t, i: 0.3, 4.0, v0=10.0)
    grip = road_max(0.3)
    early, late = at(res, "cmd", 1.0), at(res, "cmd", 4.0)
    assert 0.5 * grip < early < late < 0.85 * grip, (early, late, grip)
    assert at(res, "slip", 4.0) < PEAK_SLIP                          # adhering, below its grip
    assert res["logs"][-1]["armed"][0] == 1.0


def test_braking_mirrors_driving():
    drive, brake = mtte(), mtte()
    rng = np.random.default_rng(4)
    for k in range(3000):
        q, tm, acc = rng.uniform(0, 500, 4), rng.uniform(0, 500, 4), rng.uniform(-300, 300, 4)
        frames = [SensorFrame(t=k * 1e-3, accel=np.zeros(3), gyro=np.zeros(3), wheel_speed=np.full(4, 30.0),
                              wheel_accel=sign * acc, steer=np.zeros(4), steering_wheel_angle=0.0,
                              motor_torque=sign * tm, brake_pressure=np.zeros(4)) for sign in (1.0, -1.0)]
        out_d, log_d = drive.update(k * 1e-3, frames[0], None, ActuatorCommand(torque=q), None)
        out_b, log_b = brake.update(k * 1e-3, frames[1], None, ActuatorCommand(torque=-q), None)
        np.testing.assert_array_equal(out_b.torque, -out_d.torque)
        np.testing.assert_array_equal(log_b["armed"], log_d["armed"])
    free = simulate(None, const(-150.0), lambda t, i: 0.3, 4.0, v0=15.0)
    res = simulate(mtte(), const(-150.0), lambda t, i: 0.3, 4.0, v0=15.0)
    assert at(free, "slip", 2.0) < -0.9
    assert res["slip"][:, 0].min() > -0.3, res["slip"][:, 0].min()


def RAMP(t):
    return [100.0 * t] * 4


def test_the_start_up_problem_and_its_fixes():
    grip = road_max(1.0)
    ideal = simulate(mtte(start_up="naive"), RAMP, lambda t, i: 1.0, 6.0)
    assert np.all(ideal["cmd"] == 0.0)                                # nothing to grow from
    noisy = simulate(mtte(start_up="naive"), RAMP, lambda t, i: 1.0, 6.0, torque_noise=2.0)
    assert noisy["torque"][-1000:, 0].max() < 0.03 * grip
    compensated = simulate(mtte(start_up="naive", rate_gain=0.04), RAMP, lambda t, i: 1.0, 6.0)
    assert np.abs(compensated["torque"][:2000, 0] - compensated["demand"][:2000, 0]).max() < 15.0
    assert at(compensated, "slip", 6.0) > 0.35
    default = simulate(mtte(), RAMP, lambda t, i: 1.0, 8.0)
    adhering = default["slip"][:, 0] < PEAK_SLIP
    first_slip = int(np.argmin(adhering))
    assert 2000 < first_slip < 2600
    np.testing.assert_array_equal(default["cmd"][:first_slip], default["demand"][:first_slip])
    assert at(default, "force", 8.0) * CTX.calibration.tyre.rolling_radius[0] >= 0.93 * grip
    assert at(default, "slip", 8.0) <= 0.16
    slips = {}
    for on in (3.0, 5.0):
        res = simulate(mtte(start_up="delayed", switch_on_time=on), RAMP, lambda t, i: 1.0, 12.0)
        after = res["slip"][int(on / CTX.period) + 200:, 0]
        assert np.all(np.diff(after) <= 1e-6) and after[-1] < after[0]
        slips[on] = res["slip"][:, 0]
    assert np.all(slips[5.0][5200:] > slips[3.0][5200:])


def test_yaw_coordination_holds_its_limit_on_split_mu():
    split = lambda t, i: 0.1 if i in (0, 2) else 1.0
    y = CTX.calibration.wheel_xy[:, 1]
    radius = CTX.calibration.tyre.rolling_radius
    added = {}
    for limit in (math.inf, 200.0):
        res = simulate(mtte(yaw_moment_limit=limit), const(150.0), split, 2.0)
        added[limit] = np.array([yaw_moment(c, y, radius) - yaw_moment(d, y, radius)
                                 for c, d in zip(res["cmd"], res["demand"])])
        scale = np.array([log["yaw_scale"] for log in res["logs"]])
        if limit == 200.0:
            assert np.abs(added[limit]).max() <= limit * (1.0 + 1e-9)
            assert scale[-1, 1] < 1.0 and scale[-1, 3] < 1.0 and np.all(scale[:, [0, 2]] == 1.0)
        else:
            assert np.all(scale == 1.0)
    assert np.abs(added[math.inf][-500:]).mean() > 500.0


@pytest.mark.parametrize("field, value", [("alpha", 0.0), ("filter_time_constant", -0.1), ("start_up", "late"),
                                          ("rate_gain", 2.0), ("yaw_moment_limit", -1.0), ("arm_accel", "x")])
def test_bad_options_name_the_field(field, value):
    with pytest.raises(ConfigError) as err:
        from_mapping(MtteOptions, {field: value}, "scenario.toml", "controllers[1].options")
    assert f"controllers[1].options.{field}" in str(err.value)
    assert from_mapping(MtteOptions, {"yaw_moment_limit": math.inf}).yaw_moment_limit == math.inf


# ---- full car ------------------------------------------------------------------------------

WHEELS = ("fl", "fr", "rl", "rr")


def launch_on_ice(tmp_path, plugin: str | None):
    """The bundled launch on ice (scenarios/launch_ice.toml: seed000_ev, 1600 N m from rest,
    production_drive sensors), 3 s, with traction layer ``plugin`` taking the driver's demand
    (None: the pass-through): final speed [m/s] and final true slip per wheel."""
    layers = [{"id": "tc", "name": plugin}] if plugin else [{"id": "drive", "name": "passthrough"}]
    res = vehsim.run(vehsim.load_scenario(SCENARIOS / "launch_ice.toml", **{
        "duration": 3.0, "controller": None, "controllers": layers, "output.rrd": False, "output.parquet": False}))
    assert res.status == "ok", res.failure
    return float(res["vx"][-1]), {w: float(res[f"kappa_{w}"][-1]) for w in WHEELS}


def test_full_car_launch_on_ice(tmp_path):
    v_free, slip_free = launch_on_ice(tmp_path, None)
    v_tc, slip_tc = launch_on_ice(tmp_path, "mtte_traction")
    assert min(slip_free.values()) > 10.0, slip_free
    assert v_tc >= 1.1 * v_free, (v_tc, v_free)
    assert max(abs(k) for k in slip_tc.values()) <= 0.6, slip_tc
    assert abs(slip_tc["fl"]) < 0.05 and abs(slip_tc["fr"]) < 0.05, slip_tc
