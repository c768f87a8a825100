"""Start-up: a command imports what it needs when it needs it (issue 16). Checked by what a
fresh interpreter has imported, not by timing (timings are the benchmark's: `vehsim bench`)."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

HEAVY = ("numba", "mujoco", "scipy", "rerun", "filterpy", "qpsolvers", "pyarrow", "matplotlib")


def _imported_after(code: str, env: dict | None = None) -> set[str]:
    """The heavy top-level packages a fresh interpreter has imported after ``code``."""
    probe = f"{code}\nimport sys, json\nprint(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}})))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True,
                         env=env or os.environ.copy())
    return set(json.loads(out.stdout.strip().splitlines()[-1])) & set(HEAVY)


def test_import_vehsim_and_help_import_nothing_heavy():
    assert _imported_after("import vehsim") == set()
    code = ("import sys, contextlib, io\nfrom vehsim.cli import main\nsys.argv = ['vehsim', '--help']\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n    try:\n        main()\n"
            "    except SystemExit:\n        pass")
    assert _imported_after(code) == set()


def test_list_reads_plugin_descriptions_from_the_cache(tmp_path):
    env = os.environ | {"XDG_CACHE_HOME": str(tmp_path)}
    env.pop("NUMBA_CACHE_DIR", None)
    code = ("import contextlib, io\nfrom vehsim.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n    main(['list'])")
    first = _imported_after(code, env)          # builds the cache: imports the plug-ins
    assert "filterpy" in first
    assert list(tmp_path.glob("vehsim/plugins-*.json"))
    assert _imported_after(code, env) == set()  # then nothing heavy at all


def test_scenario_errors_before_the_plant_is_imported():
    code = ("from vehsim.errors import ConfigError\nfrom vehsim.paths import resolve_scenario\nimport vehsim\n"
            "try:\n    vehsim.load_scenario(resolve_scenario('step_steer'), duration=-1.0)\nexcept ConfigError:\n    pass")
    assert not _imported_after(code) & {"mujoco", "rerun", "pyarrow", "matplotlib"}


def test_plugin_index_matches_a_live_description_and_follows_edits(tmp_path, monkeypatch):
    from vehsim import plugin_index
    from vehsim.plugins import describe

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    cached = plugin_index.describe_all()
    live = json.loads(json.dumps(describe("controller", "passthrough"), default=str))
    assert cached["controller"]["passthrough"] == live
    assert plugin_index.describe_all() == cached          # read back from the file
    entries = {"controller": {"x": "controllers.passthrough:PassThrough"}}
    before = plugin_index.fingerprint(entries)
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    monkeypatch.syspath_prepend(str(tmp_path))
    mine = {"controller": {"x": "pkg.mod:C"}}
    first = plugin_index.fingerprint(mine)
    (pkg / "mod.py").write_text("class C: pass\n")         # a plug-in's source edited: new key
    assert plugin_index.fingerprint(mine) != first
    assert plugin_index.fingerprint(entries) == before


def test_a_sampled_frame_has_every_field_of_a_sensor_frame():
    """The sensor suite fills its frames without SensorFrame.__init__ (the ECU's hot path): a
    field added to SensorFrame must not be left out."""
    import vehsim
    from vehsim import channels as ch
    from vehsim.ecu_api import SensorFrame
    from vehsim.paths import resolve_scenario
    from vehsim.sensors import SensorSuite

    sc = vehsim.load_scenario(resolve_scenario("step_steer"))
    suite = SensorSuite(sc.sensors, sc.file.plant.dt, 1)
    frame = suite.sample(0, np.zeros((1, ch.N_TRUTH)), 0.1)
    assert set(vars(frame)) == {f.name for f in dataclasses.fields(SensorFrame)}
    with pytest.raises(dataclasses.FrozenInstanceError):
        frame.t = 1.0
    assert not frame.wheel_speed.flags.writeable and not frame.fresh.flags.writeable
