"""The ECU plug-in API: rates, data flow, and the rule that the ECU never sees the truth."""

from __future__ import annotations

import ast

import numpy as np
import pytest

import vehsim
from conftest import REPO, SCENARIOS

FORBIDDEN = {"mujoco", "vehsim.plant", "vehsim.sim", "vehsim.model", "vehsim.api", "vehsim.road"}


def test_controllers_never_import_the_plant():
    """Static check of every module under controllers/: no MuJoCo, no plant, no road truth."""
    for path in sorted((REPO / "controllers").rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                assert not any(name == f or name.startswith(f + ".") for f in FORBIDDEN), (path, name)


def test_estimator_runs_at_its_rate_and_is_recorded():
    sc = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", duration=1.0, speed_kph=60.0,
                              **{"estimator.name": "plugins_for_tests:RecordingEstimator",
                                 "estimator.options": {"rate_hz": 50.0}, "sensors.preset": "ideal"})
    res = vehsim.run(sc)
    est = res["est.recording_estimator.speed"]
    # 50 Hz: a new value every 20 steps, held in between.
    changes = np.flatnonzero(np.diff(est) != 0.0) + 1
    assert np.all(changes % 20 == 0)
    # Wheel-speed based estimate against the true speed: nominal radius vs effective radius.
    assert est[-1] == pytest.approx(res["vx"][-1], rel=0.02)


def test_plugin_by_import_path_with_bad_options_is_a_config_error():
    from vehsim.errors import ConfigError

    with pytest.raises(ConfigError, match="controller"):
        vehsim.load_scenario(SCENARIOS / "straight_coast.toml", **{
            "controller.name": "plugins_for_tests:Raises", "controller.options": {"nope": 1}})
    with pytest.raises(ConfigError, match="cannot import"):
        vehsim.load_scenario(SCENARIOS / "straight_coast.toml", **{"controller.name": "no_module_x:Thing"})


def test_passthrough_splits_torque_over_driven_wheels_only():
    """evoque_ev drives the rear axle: the front wheels get no motor torque."""
    sc = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", vehicle="evoque_ev", duration=1.0,
                              speed_kph=30.0, **{"driver.options.torque": {"kind": "constant", "amplitude": 800.0}})
    res = vehsim.run(sc)
    assert np.allclose(res["cmd.torque_fl"], 0.0) and np.allclose(res["cmd.torque_rl"][-1], 400.0)
    assert np.allclose(res["torque_motor_fl"], 0.0)
    assert res["torque_motor_rl"][-1] == pytest.approx(400.0, rel=1e-3)
