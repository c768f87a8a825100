"""Plug-ins that fail anywhere (building, reset, update), hang, exit, return what they must
not, or are not plug-ins at all: each is a failed run that names the plug-in and keeps what
was recorded, or a ConfigError at load naming the field; nothing a scenario names is called
unless it is a plug-in class."""

from __future__ import annotations

import dataclasses
import json
import math
import signal
import threading
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim.errors import ConfigError
from vehsim.scenario import PluginSpec
from vehsim.watchdog import Watchdog

COAST = SCENARIOS / "straight_coast.toml"
P = "plugins_for_tests:"


def _scenario(duration=1.0, **overrides):
    return vehsim.load_scenario(COAST, duration=duration, speed_kph=50.0, **{"output.rrd": False, **overrides})


def _estimator(name, call_timeout=None, **options):
    stage = {"name": P + name, "id": "bad", "options": options}
    return {"estimators": [stage | ({"call_timeout": call_timeout} if call_timeout else {})]}


def _layer(name, **options):
    return {"controller.name": P + name, "controller.options": options}


def _failed(res, out, at: float, *words: str) -> None:
    """A failed run at ``at`` [s] whose cause has ``words``, its channels written up to then."""
    cause = res.failure["cause"]
    assert res.status == "failed" and all(w in cause for w in words), cause
    assert res.failure["time"] == pytest.approx(at, abs=1.5e-3), res.failure
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "failed" and metrics["failure"]["cause"] == cause
    t = pq.read_table(out / "timeseries.parquet").column("t").to_numpy()
    assert t.size == res["t"].size and (at == 0.0 or t[-1] >= at - 0.002)
    assert np.all(np.isfinite(res["vx"]))


# ---- failures outside update(), and exits, interrupts, hangs in it ---------------------------

@pytest.mark.parametrize("where, fault, at, words", [
    ("init", "raise", 0.0, ("RuntimeError in estimator 'bad' (plugins_for_tests:Faulty) build",
                            "exploded on purpose")),
    ("reset", "raise", 0.0, ("RuntimeError in estimator 'bad'", "reset")),
    ("update", "raise", 0.3, ("RuntimeError in estimator 'bad'", "exploded on purpose")),
    ("update", "exit", 0.3, ("SystemExit in estimator 'bad'", ": 3")),
    ("init", "exit", 0.0, ("SystemExit in estimator 'bad'", "build")),
    ("update", "interrupt", 0.3, ("KeyboardInterrupt in estimator 'bad'",)),
    ("reset", "interrupt", 0.0, ("KeyboardInterrupt in estimator 'bad'", "reset")),
    ("update", "none", 0.3, ("estimator 'bad'", "returned None")),
])
def test_a_plug_in_failing_anywhere_is_a_failed_run(tmp_path, where, fault, at, words):
    res = vehsim.run(_scenario(**_estimator("Faulty", where=where, fault=fault, at=0.3)), tmp_path)
    _failed(res, tmp_path, at, *words)
    if at > 0:      # the estimator's own channel is kept up to its last good update
        x = res["est.bad.x"]
        assert x[-2] == pytest.approx(0.29) and np.isnan(x[0]) is np.False_


@pytest.mark.parametrize("where, fault, at", [
    ("update", "sleep", 0.3), ("update", "spin", 0.3), ("update", "sleep_catching", 0.3),
    ("reset", "sleep", 0.0), ("init", "sleep", 0.0)])
def test_a_plug_in_that_hangs_is_stopped_by_its_call_timeout(tmp_path, where, fault, at):
    """A 0.3 s limit: the hung call (a sleep, one that catches Exception around it, or a
    pure-Python endless loop) ends within the watchdog's period (50 ms) after it; the run is
    failed at the plug-in's step, the alarm handler is the one before the run."""
    before = signal.getsignal(signal.SIGALRM)
    t0 = time.perf_counter()
    res = vehsim.run(_scenario(**_estimator("Faulty", call_timeout=0.3, where=where, fault=fault, at=0.3)),
                     tmp_path)
    wall = time.perf_counter() - t0
    _failed(res, tmp_path, at, "estimator 'bad' (plugins_for_tests:Faulty)", "no answer within 0.3 s",
            "call_timeout")
    assert wall < 5.0
    assert signal.getsignal(signal.SIGALRM) == before


def test_the_watch_ends_with_the_run_and_restores_the_alarm_handler(tmp_path):
    seen = []
    previous = signal.signal(signal.SIGALRM, lambda *a: seen.append(a))
    try:
        res = vehsim.run(_scenario(duration=0.2), tmp_path)
        assert res.ok and signal.getsignal(signal.SIGALRM) is not previous
        assert not [t for t in threading.enumerate() if t.name == "vehsim-plugin-watchdog"]
        signal.raise_signal(signal.SIGALRM)      # the user's handler is back in place
        assert len(seen) == 1
        res = vehsim.run(_scenario(**_estimator("Faulty", where="update", fault="raise")), tmp_path)
        assert res.status == "failed" and len(seen) == 1
        assert not [t for t in threading.enumerate() if t.name == "vehsim-plugin-watchdog"]
    finally:
        signal.signal(signal.SIGALRM, previous)


def test_the_limit_is_not_enforced_outside_the_main_thread():
    w = Watchdog()
    th = threading.Thread(target=w.start)
    th.start()
    th.join()
    assert not w.enforced


def test_a_call_timeout_is_a_stage_option_with_a_range():
    assert _scenario(**_estimator("Faulty", call_timeout=2.5)).stack.estimators[0].call_timeout == 2.5
    with pytest.raises(ConfigError) as err:
        _scenario(**_estimator("Faulty", call_timeout=-1.0))
    assert err.value.field == "estimators[0].call_timeout"


# ---- what a plug-in hands over ----------------------------------------------------------------

@pytest.mark.parametrize("options, words", [
    ({"at": 0.5}, ("controller 'nan_torque' (plugins_for_tests:NanTorque)", "ActuatorCommand.torque_fl = nan")),
    ({"at": 0.5, "value": math.inf}, ("ActuatorCommand.torque_fl = inf", "must be finite")),
    ({"at": 0.0, "wheels": 1}, ("ActuatorCommand.torque of shape (1,), not (4,)",)),
    ({"at": 0.0, "wheels": 3}, ("shape (3,), not (4,)",)),
])
def test_a_non_finite_or_misshapen_command_is_refused_where_it_is_handed_over(tmp_path, options, words):
    res = vehsim.run(_scenario(**_layer("NanTorque", **options)), tmp_path)
    _failed(res, tmp_path, options["at"], *words)
    assert np.all(res["torque_motor_fl"] == 0.0)      # nothing reached the car
    if options["at"] > 0:
        assert np.all(np.isfinite(res["cmd.torque_fl"]))


def test_a_command_that_is_not_a_number_and_a_nan_torque_bound_are_refused(tmp_path):
    res = vehsim.run(_scenario(**_layer("FaultyLayer", fault="string", at=0.2)), tmp_path)
    _failed(res, tmp_path, 0.2, "ActuatorCommand with a value that is not a number")
    res = vehsim.run(_scenario(controllers=[{"name": P + "NanBound", "id": "upper", "options": {"at": 0.2}},
                                            {"name": "even_allocation"}], controller=None), tmp_path)
    _failed(res, tmp_path, 0.2, "controller 'upper'", "ChassisDemand.torque_max", "NaN")


# ---- rates ----------------------------------------------------------------------------------

@pytest.mark.parametrize("rate, words", [
    ("fast", ("rate_hz = 'fast'", "must be a number")), ("zero", ("rate_hz = 0.0", "> 0")),
    ("nan", ("rate_hz = nan", "finite")), ("inf", ("rate_hz = inf", "finite")),
    ("negative", ("rate_hz = -100.0", "> 0")), ("missing", ("has no rate_hz",)),
    ("odd", ("rate_hz = 300.0", "whole number of physics steps")),
])
def test_a_built_plug_in_with_a_rate_it_cannot_run_at_fails_the_run_at_zero(tmp_path, rate, words):
    res = vehsim.run(_scenario(**_layer("BadRate", rate=rate)), tmp_path)
    _failed(res, tmp_path, 0.0, "controller 'bad_rate' (plugins_for_tests:BadRate)", *words)


@pytest.mark.parametrize("name, rate, message", [
    ("LooseRate", -100.0, "> 0"), ("LooseRate", 0.0, "> 0"), ("LooseRate", math.nan, "finite"),
    ("LooseRate", "fast", "must be a number"), ("Faulty", -100.0, "allowed [0.1, 10000]"),
    ("Faulty", "fast", "must be a number"), ("Faulty", math.nan, "finite"),
])
def test_a_bad_rate_in_the_options_is_a_load_error(name, rate, message):
    with pytest.raises(ConfigError) as err:
        _scenario(**{"controller.name": P + name, "controller.options": {"rate_hz": rate}}
                  if name == "LooseRate" else _estimator(name, rate_hz=rate))
    assert err.value.field.endswith("options.rate_hz") and message in str(err.value), str(err.value)


# ---- drivers (built in the run: swapped in after load, which checks only options) --------------

def _with_driver(sc, **options):
    return dataclasses.replace(sc, file=dataclasses.replace(
        sc.file, driver=PluginSpec(name=P + "FaultyDriver", options=options)))


@pytest.mark.parametrize("options, at, words", [
    ({"where": "init", "fault": "raise"}, 0.0, ("RuntimeError in driver 'plugins_for_tests:FaultyDriver' build",)),
    ({"where": "reset", "fault": "exit"}, 0.0, ("SystemExit in driver", "reset")),
    ({"where": "update", "fault": "nan", "at": 0.4}, 0.4, ("driver", "DriverDemand.torque = nan")),
])
def test_a_failing_driver_is_a_failed_run(tmp_path, options, at, words):
    res = vehsim.run(_with_driver(_scenario(), **options), tmp_path)
    _failed(res, tmp_path, at, *words)


# ---- what may be loaded ---------------------------------------------------------------------

@pytest.mark.parametrize("field, name, options", [
    ("driver", "os:system", {"command": "touch {marker}"}),
    ("driver", P + "not_a_class", {}),
    ("driver", P + "NotAPlugin", {}),
    ("controller", P + "NotAPlugin", {}),
    ("estimator", P + "not_a_class", {}),
])
def test_only_plug_in_classes_are_ever_called(tmp_path, monkeypatch, field, name, options):
    """Naming a function (os:system) or a class without the plug-in protocol is a load error
    naming the field, and nothing was called: the marker file does not exist."""
    marker = tmp_path / "marker"
    monkeypatch.setenv("VEHSIM_TEST_MARKER", str(marker))
    options = {k: v.format(marker=marker) for k, v in options.items()}
    with pytest.raises(ConfigError) as err:
        _scenario(**{f"{field}.name": name, f"{field}.options": options})
    assert err.value.field == f"{field}.name" and err.value.value == name
    assert "not a class" in str(err.value) or "not a vehsim" in str(err.value)
    assert not marker.exists()
    with pytest.raises(ConfigError):
        vehsim.plugins.describe(field, name)
    assert not marker.exists()


@pytest.mark.parametrize("name, message", [
    (".rel:Cls", "absolute import path"), (":Cls", "absolute import path"),
    ("plugins_for_tests:", "absolute import path"), ("no_module_x:Thing", "No module named 'no_module_x'"),
    ("plugins_for_tests:Missing", "has no attribute 'Missing'"), ("raises_at_import:Thing", "RuntimeError: boom"),
    ("exits_at_import:Thing", "SystemExit"),
])
def test_bad_plug_in_names_are_load_errors_naming_the_name_field(tmp_path, monkeypatch, name, message):
    (tmp_path / "raises_at_import.py").write_text("raise RuntimeError('boom')\n")
    (tmp_path / "exits_at_import.py").write_text("import sys\nsys.exit(3)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for field in ("driver", "controller"):
        with pytest.raises(ConfigError) as err:
            _scenario(**{f"{field}.name": name})
        assert err.value.field == f"{field}.name" and message in str(err.value), str(err.value)
    with pytest.raises(ConfigError) as err:
        _scenario(estimators=[{"name": name}])
    assert err.value.field == "estimators[0].name"
