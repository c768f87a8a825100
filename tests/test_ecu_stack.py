"""The ECU stack: composition from TOML, its load errors, calibration apart from the truth,
sensor freshness, recording of plug-in signals and compute time."""

from __future__ import annotations

import numpy as np
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim.errors import ConfigError

COAST = SCENARIOS / "straight_coast.toml"


def _scenario(duration=0.5, **overrides):
    if "controllers" in overrides:
        overrides["controller"] = None     # straight_coast.toml has a single [controller] table
    return vehsim.load_scenario(COAST, duration=duration, **{"output.rrd": False, **overrides})


def _est(name, id=None, **kw):
    return {"name": name, **({"id": id} if id else {}), **kw}


# ---- composition ------------------------------------------------------------------------------

def test_estimators_run_in_dependency_order_whatever_the_listing():
    """A consumer listed before its producer runs after it: est.double.x = 2 x est.speed.vx at
    every update (same step), est.quad.x = 2 x est.double.x."""
    sc = _scenario(estimators=[_est("plugins_for_tests:Scale", "quad", inputs={"x": "double.x"}),
                               _est("plugins_for_tests:Scale", "double", inputs={"x": "speed.vx"}),
                               _est("naive_speed", "speed")])
    assert [s.id for s in sc.stack.estimators] == ["speed", "double", "quad"]
    res = vehsim.run(sc)
    np.testing.assert_allclose(res["est.double.x"], 2 * res["est.speed.vx"], rtol=1e-12)
    np.testing.assert_allclose(res["est.quad.x"], 2 * res["est.double.x"], rtol=1e-12)
    np.testing.assert_array_equal(res["est.double.seen"], res["est.speed.vx"])
    assert res.units["est.double.x"] == "m/s" and res.units["ecu.quad.compute_us"] == "us"


def test_an_unbound_input_binds_to_the_only_producer():
    sc = _scenario(estimators=[_est("kalman_speed", "kf"), _est("wheel_slip", "slip")])
    assert sc.stack.estimators[1].bindings == {"vx": ("kf", "vx"), "radius_scale": ("kf", "radius_scale")}
    sc = _scenario(estimators=[_est("naive_speed", "v"), _est("wheel_slip", "slip")])
    assert sc.stack.estimators[1].bindings == {"vx": ("v", "vx")}     # optional: left unbound
    sc = _scenario(estimators=[_est("kalman_speed", "kf"), _est("wheel_slip", "slip", inputs={"radius_scale": False})])
    assert sc.stack.estimators[1].bindings == {"vx": ("kf", "vx")}    # optional set false: unbound


@pytest.mark.parametrize("estimators, field, message", [
    ([_est("wheel_slip")], "estimators[0].inputs.vx", "missing input 'vx'"),
    ([_est("naive_speed", "a"), _est("kalman_speed", "b"), _est("wheel_slip")],
     "estimators[2].inputs.vx", "published by a, b"),
    ([_est("naive_speed", "a"), _est("wheel_slip", inputs={"vx": "nope.vx"})],
     "estimators[1].inputs.vx", "no estimator with id 'nope'"),
    ([_est("naive_speed", "a"), _est("wheel_slip", inputs={"vx": "a.vy"})],
     "estimators[1].inputs.vx", "has no output 'vy'"),
    ([_est("naive_speed", "a"), _est("wheel_slip", inputs={"vx": False})],
     "estimators[1].inputs.vx", "input 'vx' is required"),
    ([_est("naive_speed", "a"), _est("wheel_slip", inputs={"speed": "a.vx"})],
     "estimators[1].inputs.speed", "unknown input"),
    ([_est("naive_speed", "a"), _est("wheel_slip", "b", inputs={"vx": "b.vx"})],
     "estimators[1].inputs.vx", "cannot consume its own output"),
    ([_est("naive_speed", "v"), _est("wheel_slip", "a"), _est("wheel_slip", "b", inputs={"vx": "a.kappa"})],
     "estimators[2].inputs.vx", "is per-wheel [-], this input needs [m/s]"),
    ([_est("plugins_for_tests:Scale", "a", inputs={"x": "b.x"}),
      _est("plugins_for_tests:Scale", "b", inputs={"x": "a.x"})], "inputs", "a -> b -> a"),
    ([_est("naive_speed", "a"), _est("kalman_speed", "a")], "estimators[1].id", "already the id"),
    ([_est("naive_speed", "Bad-Id")], "estimators[0].id", "lower-case letters"),
    ([_est("fuzzy_speed", options={"slip_breakpoints": [0.05, 0.02, 0.1]})],
     "estimators[0].options.slip_breakpoints", "must increase"),
    ([_est("kalman_speed", options={"gate": -1.0})], "estimators[0].options.gate", "allowed [0.5, 100]"),
    ([_est("kalman_speed", options={"nope": 1.0})], "estimators[0].options.nope", "unknown key"),
    ([_est("no_such_estimator")], "estimators[0].name", "unknown estimator"),
    ([_est("naive_speed", options={"rate_hz": 300.0})], "estimators[0].options.rate_hz",
     "whole number of physics steps"),
])
def test_bad_stacks_are_load_errors_naming_the_field(estimators, field, message):
    with pytest.raises(ConfigError) as err:
        _scenario(estimators=estimators)
    assert field in err.value.field and message in str(err.value), str(err.value)
    assert str(COAST) in str(err.value)


@pytest.mark.parametrize("controllers, message", [
    ([{"name": "even_allocation"}], "takes ChassisDemand, but the layer above produces DriverDemand"),
    ([{"name": "chassis_demand"}], "must produce an ActuatorCommand"),
    ([{"name": "passthrough"}, {"name": "passthrough", "id": "p2"}],
     "takes DriverDemand, but the layer above produces ActuatorCommand"),
])
def test_ill_typed_controller_chains_are_load_errors(controllers, message):
    with pytest.raises(ConfigError, match=message):
        _scenario(controllers=controllers)


def test_legacy_single_tables_still_load_and_not_beside_the_new_ones():
    sc = _scenario(**{"estimator.name": "naive_speed", "controller.name": "passthrough"})
    assert [s.id for s in sc.stack.estimators] == ["naive_speed"]
    assert [s.where for s in sc.stack.controllers] == ["controller"]
    with pytest.raises(ConfigError, match="not both"):
        _scenario(**{"estimator.name": "naive_speed"}, estimators=[_est("kalman_speed")])


def test_a_stack_file_is_one_definition_and_overrides_reach_into_it():
    sc = vehsim.load_scenario(SCENARIOS / "speed_estimation_braking.toml",
                              **{"estimators[2].options.gate": 4.0})
    assert sc.stack.file.endswith("stacks/speed_estimation.toml")
    assert [s.id for s in sc.stack.estimators] == ["naive", "fuzzy", "kalman", "slip"]
    assert sc.stack.estimators[2].options == {"use_gnss": False, "gate": 4.0}
    with pytest.raises(ConfigError, match="takes its stack from"):
        vehsim.scenario_from_dict({"name": "x", "vehicle": "seed000_ev", "duration": 1.0,
                                   "stack": "speed_estimation", "estimators": []})
    with pytest.raises(ConfigError, match="stack file not found"):
        vehsim.scenario_from_dict({"name": "x", "vehicle": "seed000_ev", "duration": 1.0, "stack": "nope"})


def test_chassis_demand_over_even_allocation_commands_what_passthrough_does():
    """Two layers (driver demand -> chassis demand -> equal split) against the one-layer
    passthrough on a steered, driven run: the same commands to rounding, the same car."""
    base = dict(duration=1.5, **{"driver.options.torque": {"kind": "step", "amplitude": 800.0, "start": 0.2},
                                 "driver.options.steer": {"kind": "step", "amplitude": 30.0, "start": 0.5}})
    a = vehsim.run(_scenario(**base))
    b = vehsim.run(_scenario(**base, controllers=[{"name": "chassis_demand"}, {"name": "even_allocation"}]))
    for name in ("cmd.torque_fl", "cmd.torque_rr", "cmd.steer_front", "yaw_rate", "vx"):
        np.testing.assert_allclose(b[name], a[name], rtol=1e-9, atol=1e-9, err_msg=name)
    np.testing.assert_allclose(b["ctrl.chassis_demand.fx"], b["driver.torque"] / 0.325, rtol=1e-12)


def test_even_allocation_makes_the_asked_yaw_moment():
    """F_i = w_i Fx - y_i Mz / sum y^2: the forces give back Fx and Mz = -sum y_i F_i."""
    from conftest import plugin_context
    from controllers.allocation.even import EvenAllocation, EvenOptions
    from vehsim.ecu_api import NO_INPUTS, ChassisDemand

    for split in ("equal", "static_load"):
        alloc = EvenAllocation(EvenOptions(split=split))
        ctx = plugin_context("seed000_ev")
        alloc.reset(ctx)
        cmd, log = alloc.update(0.0, None, NO_INPUTS, ChassisDemand(fx=1000.0, mz=300.0), None)
        y = ctx.vehicle.wheel_xy[:, 1]
        assert log["fx_wheel"].sum() == pytest.approx(1000.0) and -(y * log["fx_wheel"]).sum() == pytest.approx(300.0)
        np.testing.assert_allclose(cmd.torque, log["fx_wheel"] * 0.325)


# ---- calibration apart from the truth -------------------------------------------------------------

def test_the_ecu_is_calibrated_from_its_own_files():
    """vehicle_set changes the car, never the ECU; [ecu] changes the ECU, never the car."""
    sc = _scenario(**{"vehicle_set.mass.total": 1600.0, "vehicle_set.mass.sprung": 1458.0})
    assert sc.vehicle.mass.total == 1600.0 and sc.calibration.vehicle.mass.total == 1412.0
    assert sc.driver_calibration.vehicle.mass.total == 1600.0     # the test driver drives the car
    sc = _scenario(**{"ecu.mass_scale": 1.15, "ecu.tyre": "pacejka_205_60R15"})
    cal = sc.calibration
    assert sc.vehicle.mass.total == 1412.0 and cal.vehicle.mass.total == pytest.approx(1623.8)
    assert cal.vehicle.mass.sprung == pytest.approx(1270.0 + 211.8)
    assert cal.tyre.name == "pacejka_205_60R15" and sc.tyre.name == "ev_225_55R17"
    assert cal.tyre.rolling_radius[0] == pytest.approx(0.3036, abs=5e-4)
    with pytest.raises(ConfigError, match="ecu.tyre"):
        _scenario(**{"ecu.tyre": "no_tyre"})


# ---- sensor frames, signals, timing -----------------------------------------------------------------

def test_freshness_is_per_update_of_each_plug_in():
    """With 100 Hz groups and GNSS at 10 Hz, a 100 Hz estimator sees fresh wheel speeds at
    every update and a fresh GNSS fix at every tenth; a 50 Hz one sees every fix too
    (freshness accumulates between its updates)."""
    sc = _scenario(duration=1.0, **{"sensors.preset": "production", "sensors.gnss.enabled": True},
                   estimators=[_est("plugins_for_tests:Freshness", "f100"),
                               _est("plugins_for_tests:Freshness", "f40", options={"rate_hz": 40.0})])
    res = vehsim.run(sc)
    t = res["t"]
    # 40 Hz: the stack ticks every 5 ms (gcd of 10 and 25 steps); between two of its updates
    # (25 ms) the wheel speeds sample 2 or 3 times and a fix may come, at ticks it skips
    for pid, every in (("f100", 10), ("f40", 25)):
        updates = np.arange(0, t.size, every)
        assert np.all(res[f"est.{pid}.wheel_fresh"][updates] == 1.0), pid
        fixes = updates[res[f"est.{pid}.gnss_fresh"][updates] == 1.0]
        assert len(fixes) == 10, (pid, fixes)
    assert np.all(np.diff(res["est.f100.wheel_stamp"][::10][1:]) == pytest.approx(0.01))


def test_compute_time_is_recorded_per_plug_in():
    res = vehsim.run(_scenario(estimators=[_est("naive_speed", "speed")]))
    for pid in ("speed", "passthrough"):
        us = res[f"ecu.{pid}.compute_us"]
        assert np.all(us[~np.isnan(us)] > 0.0)
        m = res.metrics["metrics"]
        assert m[f"ecu_{pid}_compute_us_max"]["value"] >= m[f"ecu_{pid}_compute_us_mean"]["value"] > 0.0
        assert res.metrics["ecu"]["compute"][pid]["updates"] == 50
    assert res.metrics["ecu"]["stack"]["estimators"][0]["name"] == "naive_speed"


def test_a_failing_or_undeclared_estimator_stops_the_run_with_its_name(tmp_path):
    res = vehsim.run(_scenario(estimators=[_est("plugins_for_tests:Undeclared", "bad")]), tmp_path / "u")
    assert res.status == "failed" and "'bad'" in res.failure["cause"] and "undeclared" in res.failure["cause"]
    assert (tmp_path / "u" / "timeseries.parquet").is_file()
    res = vehsim.run(_scenario(estimators=[_est("plugins_for_tests:ScalarForWheels", "one")]))
    assert res.status == "failed" and "a per-wheel signal is 4 values" in res.failure["cause"]


def test_calibration_and_frames_are_read_only():
    """No plug-in can change what the others were calibrated with or measured."""
    sc = _scenario()
    with pytest.raises(ValueError, match="read-only"):
        sc.calibration.tyre.rolling_radius[0] = 0.4
    with pytest.raises(TypeError):
        sc.calibration.tyre.params["UNLOADED_RADIUS"] = 0.4
    from vehsim import channels as ch
    from vehsim.sensors import SensorSuite
    frame = SensorSuite(sc.sensors, 0.001, 1).sample(0, np.zeros((1, ch.N_TRUTH)), 0.0)
    with pytest.raises(ValueError, match="read-only"):
        frame.wheel_speed[0] = 1.0


def test_stack_errors_name_the_stack_file_and_a_default_controller_gives_way(tmp_path):
    stack = tmp_path / "mystack.toml"
    stack.write_text('[[estimators]]\nname = "kalman_speed"\noptions = { gate = -1.0 }\n')
    with pytest.raises(ConfigError) as err:
        _scenario(stack=str(stack))      # straight_coast.toml has [controller] name = "passthrough"
    assert str(stack) in str(err.value) and "estimators[0].options.gate" in str(err.value)
    stack.write_text('[[estimators]]\nname = "naive_speed"\n')
    sc = _scenario(stack=str(stack))
    assert [s.name for s in sc.stack.controllers] == ["passthrough"]


def test_ecu_vehicle_set_errors_name_the_scenario_field():
    with pytest.raises(ConfigError) as err:
        _scenario(**{"ecu.vehicle_set.mass.cg_height": -1.0})
    assert str(COAST) in str(err.value) and "ecu.vehicle_set.mass.cg_height" in err.value.field
