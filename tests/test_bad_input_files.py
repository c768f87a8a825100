"""Bad input files and values that used to end in a traceback, run silently or give a
misleading message (issue 10): each exits 2 with ``FILE: FIELD = VALUE: ALLOWED``."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, SCENARIOS

from vehsim.cli import main
from vehsim.errors import ConfigError, shown

GOOD = (SCENARIOS / "step_steer.toml").read_text()
TIR = (REPO / "models" / "tyres" / "ev_225_55R17.tir").read_text()
VEHICLE = (REPO / "models" / "vehicles" / "seed000_ev.toml").read_bytes()


def _error(tmp_path: Path, capsys, scenario: str | bytes, *args: str) -> str:
    """The message of ``vehsim run`` on ``scenario`` (text of bad.toml), which must exit 2
    without writing anything."""
    path = tmp_path / "bad.toml"
    path.write_bytes(scenario if isinstance(scenario, bytes) else scenario.encode())
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--quiet", *args])
    err = capsys.readouterr().err
    assert code == 2, err
    assert not out.exists()
    assert err.startswith("vehsim: error: ") and "Traceback" not in err, err
    return err


def _with_tyre(tmp_path: Path, text: str | bytes, name: str = "t.tir") -> str:
    tir = tmp_path / name
    tir.write_bytes(text if isinstance(text, bytes) else text.encode())
    return GOOD.replace("seed = 1\n", f'seed = 1\ntyre = "{tir}"\n')


def _tir_value(key: str, value: str) -> str:
    text, n = re.subn(rf"^{key} +=.*$", f"{key} = {value}", TIR, flags=re.MULTILINE)
    assert n == 1
    return text


# ---- tracebacks ------------------------------------------------------------------------------
def test_scenario_not_utf8(tmp_path, capsys):
    err = _error(tmp_path, capsys, GOOD.encode() + b"\n# caf\xe9\n")
    assert "bad.toml: <encoding> = 'byte 0xe9 on line 26'" in err and "UTF-8" in err


def test_vehicle_and_road_not_utf8(tmp_path, capsys):
    (tmp_path / "v.toml").write_bytes(VEHICLE.replace(b"[mass]", b"# \xff\n[mass]", 1))
    err = _error(tmp_path, capsys, GOOD.replace('"seed000_ev"', f'"{tmp_path / "v.toml"}"'))
    assert "v.toml: <encoding> = 'byte 0xff on line" in err
    (tmp_path / "r.toml").write_bytes(b'name = "r"\n[friction]\nbase = 1.0 # \xc3(\n')
    err = _error(tmp_path, capsys, GOOD.replace('"dry_asphalt"', f'"{tmp_path / "r.toml"}"'))
    assert "r.toml: <encoding> = 'byte 0xc3 on line 3'" in err


@pytest.mark.parametrize("data", [bytes(range(256)) * 4, TIR.encode() + b"\n\x00\xff"])
def test_binary_tir(tmp_path, capsys, data):
    err = _error(tmp_path, capsys, _with_tyre(tmp_path, data))
    assert "t.tir: file = " in err and "NUL bytes" in err


@pytest.mark.parametrize("nested", ["x = " + "[" * 500 + "]" * 500,
                                    "[sensors.x]\na = " + "{ b = " * 500 + "1" + " }" * 500])
def test_toml_nested_500_levels(tmp_path, capsys, nested):
    text = (nested + "\n" + GOOD) if nested.startswith("x") else (GOOD + "\n" + nested + "\n")
    err = _error(tmp_path, capsys, text)
    assert "bad.toml: <syntax>" in err and "at most 32 levels" in err


def test_nesting_beyond_the_limit_within_recursion(tmp_path, capsys):
    """40 levels parse (below the recursion limit) but are no scenario: the depth check."""
    err = _error(tmp_path, capsys, GOOD + "\n[sensors.x]\na = " + "[" * 40 + "]" * 40 + "\n")
    assert "bad.toml: sensors.x.a" in err and "at most 32 levels" in err


def test_set_value_nested_500_levels(tmp_path, capsys):
    err = _error(tmp_path, capsys, GOOD, "--set", "sensors.x=" + "[" * 500 + "]" * 500)
    assert "--set" in err and "nested" in err


@pytest.mark.parametrize("content", [b"PAR1 this is not a parquet file PAR1", b""])
def test_corrupt_replay_parquet(tmp_path, capsys, content):
    trace = tmp_path / "trace.parquet"
    trace.write_bytes(content)
    text = GOOD.replace('name = "open_loop"\n[driver.options]\nspeed_kph = 80.0\n'
                        'steer = { kind = "step", amplitude = 30.0, start = 1.0, rise_time = 0.15 }',
                        f'name = "replay"\n[driver.options]\nfile = "{trace}"')
    assert "replay" in text
    err = _error(tmp_path, capsys, text)
    assert "bad.toml: driver.options.file" in err and "readable Parquet file" in err


def test_replay_csv_not_utf8(tmp_path, capsys):
    trace = tmp_path / "trace.csv"
    trace.write_bytes(b"t,steering_wheel_angle_deg\n0,1\n1,\xff\n")
    text = GOOD.replace('name = "open_loop"\n[driver.options]\nspeed_kph = 80.0\n'
                        'steer = { kind = "step", amplitude = 30.0, start = 1.0, rise_time = 0.15 }',
                        f'name = "replay"\n[driver.options]\nfile = "{trace}"')
    err = _error(tmp_path, capsys, text)
    assert "bad.toml: driver.options.file" in err and "CSV" in err


def test_fnomin_tiny_no_overflow(tmp_path, capsys):
    err = _error(tmp_path, capsys, _with_tyre(tmp_path, _tir_value("FNOMIN", "1e-300")))
    assert "t.tir: FNOMIN = 1e-300: allowed [100, 1e+06] N" in err


# ---- accepted silently -----------------------------------------------------------------------
@pytest.mark.parametrize("driven, needle", [("[]", "at least 1 items"), ('["fl", "fl"]', "at most once")])
def test_motor_driven(tmp_path, capsys, driven, needle):
    err = _error(tmp_path, capsys, GOOD + f"\n[vehicle_set.motor]\ndriven = {driven}\n")
    assert "bad.toml: vehicle_set.motor.driven = " in err and needle in err


@pytest.mark.parametrize("key, value, allowed", [
    ("UNLOADED_RADIUS", "1e6", "allowed [0.1, 2] m"),
    ("LMUX", "-1", "allowed (0, 100] (scaling factor)"),
    ("PKY1", "0", "|value| in [0.01, 1000]"),
    ("QSX13", "1e30", "|value| in [0, 1e+06]"),
    ("VERTICAL_STIFFNESS", "10", "allowed [10000, 1e+08] N/m"),
])
def test_tir_physical_ranges(tmp_path, capsys, key, value, allowed):
    err = _error(tmp_path, capsys, _with_tyre(tmp_path, _tir_value(key, value)))
    assert f"t.tir: {key} = {float(value)!r}: {allowed}" in err


def test_tir_with_only_fittyp(tmp_path, capsys):
    err = _error(tmp_path, capsys, _with_tyre(tmp_path, "[MODEL]\nFITTYP = 61\n"))
    assert "t.tir: UNLOADED_RADIUS = <missing>: must be given" in err


@pytest.mark.parametrize("jobs", ["0", "-3", "100000"])
def test_sweep_jobs(tmp_path, capsys, jobs):
    out = tmp_path / "sweep"
    code = main(["sweep", "step_steer", "--grid", "duration=0.1", "--jobs", jobs, "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and f"--jobs = {jobs}: allowed [1, 256]" in err, err
    assert not out.exists()


# ---- messages --------------------------------------------------------------------------------
def test_vehicle_set_error_names_the_scenario_field(tmp_path, capsys):
    err = _error(tmp_path, capsys, GOOD, "--set", "vehicle_set.mass.total=-5")
    assert "bad.toml: vehicle_set.mass.total = -5.0: allowed [1, 100000] kg" in err
    assert "site-packages" not in err and "models/vehicles" not in err
    # a cross-field check the override breaks: also reported against the scenario
    err = _error(tmp_path, capsys, GOOD, "--set", "vehicle_set.mass.total=500")
    assert "bad.toml: vehicle_set.mass.sprung" in err and "mass.total = 500" in err


def test_inline_road_error_has_the_road_prefix(tmp_path, capsys):
    err = _error(tmp_path, capsys, GOOD.replace('road = "dry_asphalt"', "road = { friction = { base = 7.0 } }"))
    assert "bad.toml: road.friction.base = 7.0" in err


@pytest.mark.parametrize("text, key, line", [
    (GOOD.replace("seed = 1\n", "seed = 1\nseed = 2\n"), "seed", 10),
    (GOOD.replace("speed_kph = 80.0\n\n[driver]", "speed_kph = 80.0\nspeed_kph = 90.0\n\n[driver]"),
     "initial.speed_kph", 13),
])
def test_duplicate_toml_key_is_named(tmp_path, capsys, text, key, line):
    err = _error(tmp_path, capsys, text)
    assert f"bad.toml: {key} = 'given twice (line {line})'" in err


def test_huge_value_is_cut(tmp_path, capsys):
    """The issue's 50 MB value made a 75 MB message; 5 MB here (tomllib takes 2 s to read it)."""
    err = _error(tmp_path, capsys, GOOD.replace("seed = 1", 'seed = "' + "x" * 5_000_000 + '"'))
    assert len(err) < 1000 and "... (5000000 chars)" in err and "bad.toml: seed = 'xxx" in err


def test_shown_is_safe_for_any_value():
    assert shown(1e-300) == "1e-300" and shown(float("inf")) == "inf"
    nested: list = []
    for _ in range(100_000):
        nested = [nested]
    assert shown(nested) == "<list>"                      # repr would overflow the stack
    assert shown(10 ** 5000) == "<int>"                   # repr refuses > 4300 digits
    assert len(str(ConfigError("f", "k" * 10_000, "v", "a"))) < 400


# ---- paths -----------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["/tmp/vehsim_abs_x", "../../x", "a/b", ".hidden", "", "x" * 101])
def test_scenario_name_is_a_file_name(tmp_path, capsys, name):
    text = GOOD.replace('name = "step_steer"', f'name = "{name}"')
    path = tmp_path / "bad.toml"
    path.write_text(text)
    cwd = os.getcwd()
    os.chdir(tmp_path)              # the default output directory is runs/<name>
    try:
        code = main(["run", str(path), "--quiet", "--duration", "0.1"])
    finally:
        os.chdir(cwd)
    err = capsys.readouterr().err
    assert code == 2 and "bad.toml: name = " in err and "a file name" in err, err
    assert not (tmp_path / "runs").exists() and not Path("/tmp/vehsim_abs_x").exists()


def test_tir_link_to_another_file_is_not_echoed(tmp_path, capsys):
    secret = tmp_path / "secret.txt"
    secret.write_text("hunter2-password-line\nroot:x:0:0\n")
    (tmp_path / "s.tir").symlink_to(secret)
    err = _error(tmp_path, capsys, GOOD.replace("seed = 1\n", f'seed = 1\ntyre = "{tmp_path / "s.tir"}"\n'))
    assert "s.tir: line 1 = <21 characters, not shown>" in err and "hunter2" not in err


@pytest.mark.parametrize("field", ["vehicle", "road", "tyre"])
def test_names_the_system_cannot_look_up(tmp_path, capsys, field):
    """A name too long for the file system, or with a NUL byte: not found, no OSError."""
    for name in ("a" * 300 + ".toml", "a\\u0000b.toml"):
        value = name.replace(".toml", ".tir") if field == "tyre" else name
        text = GOOD.replace("seed = 1\n", f'seed = 1\n{field} = "{value}"\n') if field == "tyre" else \
            re.sub(rf'^{field} = ".*"$', lambda m, value=value: f'{field} = "{value}"', GOOD, flags=re.MULTILINE)
        err = _error(tmp_path, capsys, text)
        assert f"{field} = " in err and "not found" in err


# ---- vehsim tyre fit ------------------------------------------------------------------------
FIT_HEADER = "Fz[N],kappa[-],alpha[rad],gamma[rad],Vx[m/s],Fx[N],Fy[N]\n"


@pytest.mark.parametrize(("text", "args", "expected"), [
    ("", (), "header = '': a header row with columns Fz kappa alpha gamma Vx Fx Fy"),
    ("Fz,kappa,alpha,gamma,Vx,Fx\n4000,0,0,0,20,0\n", (), "must contain column 'Fy'"),
    (FIT_HEADER, (), "rows = 0: a header row"),
    (FIT_HEADER + "4000,0.1,0,0,20,x,0\n", (), "row 2 column Fx = 'x': a number"),
    (FIT_HEADER + "4000,0.1,0,0,20,nan,0\n", (), "row 2 column Fx = 'nan': a finite number"),
    (FIT_HEADER + "-5,0.1,0,0,20,1,0\n", (), "row 2 column Fz = -5.0: allowed >= 0 N"),
    (FIT_HEADER + "".join(f"4000,{k / 100},0.1,0,20,{k},-900\n" for k in range(1, 40)), (),
     "rows for group fx (pure longitudinal) = 0: at least 22 rows with |alpha| <= 0.005 rad"),
    (FIT_HEADER + "4000,0.1,0,0,20,1,0\n", ("--groups", "fx,lateral"), "groups[1] = 'lateral': must be one of"),
    (FIT_HEADER + "4000,0.1,0,0,20,1,0\n", ("--population", "2"), "population = 2: allowed [4, 100000]"),
    (FIT_HEADER + "4000,0.1,0,0,20,1,0\n", ("--groups", ","), "groups = []: must be an array of at least 1"),
    (FIT_HEADER + "4000,0.1,0,0,20,1,0\n", ("--mode", "333"), "--mode = 333: one of (111"),
    (FIT_HEADER + "4000,0.1,0,0,20,1,0\n", ("--start", "no_such_tyre"), "--start = 'no_such_tyre': tyre file not found"),
])
def test_tyre_fit_bad_input(tmp_path, capsys, text, args, expected):
    """Bad data or options: exit 2, the file, field, value and what is allowed; nothing written."""
    data = tmp_path / "data.csv"
    data.write_text(text)
    code = main(["tyre", "fit", str(data), "--out", str(tmp_path / "fit.tir"), "--quiet", *args])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("vehsim: error: ") and "Traceback" not in err, err
    assert expected in err, err
    assert not (tmp_path / "fit.tir").exists()


def test_tyre_fit_bad_files(tmp_path, capsys):
    """A missing data file, a Parquet file without the per-wheel channels, a corrupt one."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"t": [0.0, 0.1], "vx": [20.0, 20.0]}), tmp_path / "timeseries.parquet")
    (tmp_path / "bad.parquet").write_bytes(b"PAR1 not really")
    for path, expected in ((tmp_path / "none.csv", "file = "), (tmp_path / "timeseries.parquet", "channel = 'fz_fl'"),
                           (tmp_path / "bad.parquet", "a readable Parquet file")):
        assert main(["tyre", "fit", str(path), "--out", str(tmp_path / "f.tir"), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert str(path) in err and expected in err and "Traceback" not in err, err


# ---- the exit code and stderr of the command ---------------------------------------------
@pytest.mark.parametrize("case", ["not_utf8", "nested", "fnomin"])
def test_subprocess_exit_2_without_traceback(tmp_path, case):
    scenario = tmp_path / "bad.toml"
    if case == "not_utf8":
        scenario.write_bytes(GOOD.encode() + b"\n\xff\n")
    elif case == "nested":
        scenario.write_text("x = " + "[" * 500 + "]" * 500 + "\n" + GOOD)
    else:
        scenario.write_text(_with_tyre(tmp_path, _tir_value("FNOMIN", "1e-300")))
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    r = subprocess.run([sys.executable, "-m", "vehsim.cli", "run", str(scenario), "--out",
                        str(tmp_path / "out"), "--quiet"], capture_output=True, text=True, env=env,
                       timeout=300, check=False)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and r.stderr.startswith("vehsim: error: "), r.stderr
