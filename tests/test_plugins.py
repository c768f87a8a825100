"""The ECU plug-in API: rates, data flow, and the rule that the ECU never sees the truth."""

from __future__ import annotations

import ast
import sys

import numpy as np
import pytest

import vehsim
from conftest import REPO, SCENARIOS

# What controllers/ may import (DESIGN, "the ECU side", rule 1): the ECU contract, the
# standard library, the numerical and filter libraries, the fuzzy library, and itself.
ALLOWED = {"vehsim.ecu_api", "controllers", "numpy", "scipy", "filterpy", "qpsolvers", "osqp", "simpful"}


def _imports(path):
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def test_controllers_import_only_the_ecu_contract():
    """Static check (AST) of every module under controllers/: from vehsim only vehsim.ecu_api
    (no MuJoCo, no plant, no road, no plant tyre kernels), otherwise the allowed libraries."""
    stdlib = set(sys.stdlib_module_names) | {"__future__"}
    bad = []
    for path in sorted((REPO / "controllers").rglob("*.py")):
        for name in _imports(path):
            top = name.split(".")[0]
            if top in stdlib or any(name == a or name.startswith(a + ".") for a in ALLOWED):
                continue
            bad.append((str(path.relative_to(REPO)), name))
    assert not bad, bad


def test_the_import_check_catches_a_forbidden_import(tmp_path):
    """The check above can fail: a module importing the plant is reported."""
    f = tmp_path / "bad.py"
    f.write_text("import numpy as np\nfrom vehsim.plant import Plant\nfrom vehsim.ecu_api import Signal\n")
    assert [n for n in _imports(f) if not n.startswith(("numpy", "vehsim.ecu_api"))] == ["vehsim.plant"]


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
