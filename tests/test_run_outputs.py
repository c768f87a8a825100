"""Run outputs survive kills and signals, one writer per directory, unusable --out found first.

The contract (vehsim.run_dir): a directory holds a run when metrics.json exists, and that
run's files are the ones metrics.json lists, each complete and readable."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim import api
from vehsim.cli import main
from vehsim.errors import ConfigError
from vehsim.interrupt import RunInterrupted
from vehsim.run_dir import open_run_dir


def _scenario(duration=0.3, **extra):
    return vehsim.load_scenario(SCENARIOS / "straight_coast.toml", duration=duration, speed_kph=40.0, **extra)


def _assert_complete(run_dir):
    """metrics.json exists and every file it lists is there and readable."""
    m = json.loads((run_dir / "metrics.json").read_text())
    for name in m["outputs"]:
        assert (run_dir / name).is_file(), name
        if name.endswith(".parquet"):
            pq.read_table(run_dir / name)
    assert not list(run_dir.glob(".*.tmp"))
    return m


def test_a_run_lists_its_outputs_and_leaves_no_temporaries(tmp_path):
    res = vehsim.run(_scenario(), tmp_path / "r")
    m = _assert_complete(tmp_path / "r")
    assert set(m["outputs"]) == {"timeseries.parquet", "ecu_timing.parquet", "run.rrd", "metrics.json"}
    assert res.paths["metrics"] == tmp_path / "r" / "metrics.json"


def test_a_run_without_parquet_removes_the_previous_runs_parquet(tmp_path):
    vehsim.run(_scenario(), tmp_path / "r")
    vehsim.run(_scenario(**{"output.parquet": False}), tmp_path / "r")
    m = _assert_complete(tmp_path / "r")
    assert "timeseries.parquet" not in m["outputs"]
    assert not (tmp_path / "r" / "timeseries.parquet").exists()
    assert not (tmp_path / "r" / "ecu_timing.parquet").exists()


@pytest.mark.parametrize("case", ["file", "under_file", "dev_null", "parquet_is_dir"])
def test_an_unusable_out_is_refused_before_the_simulation(tmp_path, monkeypatch, case):
    def never(*a, **k):
        raise AssertionError("simulated although --out cannot take the outputs")

    monkeypatch.setattr(api, "simulate", never)
    (tmp_path / "f").write_text("x")
    out = {"file": tmp_path / "f", "under_file": tmp_path / "f" / "run", "dev_null": "/dev/null",
           "parquet_is_dir": tmp_path / "d"}[case]
    if case == "parquet_is_dir":
        (tmp_path / "d" / "timeseries.parquet").mkdir(parents=True)
    with pytest.raises(ConfigError) as err:
        vehsim.run(_scenario(), out)
    assert err.value.field == "--out" and str(out) in str(err.value)


def test_the_cli_names_the_bad_out_and_exits_2(tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    assert main(["run", "straight_coast", "--out", str(tmp_path / "f" / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and str(tmp_path / "f" / "x") in err and "Traceback" not in err


def test_a_second_writer_into_the_same_directory_is_refused(tmp_path):
    with open_run_dir(tmp_path / "r"):
        with pytest.raises(ConfigError, match="another vehsim run"):
            vehsim.run(_scenario(), tmp_path / "r")
    vehsim.run(_scenario(), tmp_path / "r")      # free again once the first writer is done
    _assert_complete(tmp_path / "r")


def test_stale_temporaries_of_a_killed_writer_are_cleared(tmp_path):
    (tmp_path / "r").mkdir()
    stale = tmp_path / "r" / ".timeseries.parquet.99999.tmp"
    stale.write_bytes(b"PAR1 half")
    vehsim.run(_scenario(), tmp_path / "r")
    assert not stale.exists()
    _assert_complete(tmp_path / "r")


def test_a_write_that_dies_leaves_the_previous_run_whole(tmp_path, monkeypatch):
    """A writer that fails (or is killed) before the renames: the final names still hold the
    previous run, complete; nothing half-written is visible."""
    vehsim.run(_scenario(), tmp_path / "r")
    before = json.loads((tmp_path / "r" / "metrics.json").read_text())

    def broken(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(api, "write_recording", broken)
    with pytest.raises(OSError):
        vehsim.run(_scenario(duration=0.5), tmp_path / "r")
    after = _assert_complete(tmp_path / "r")
    assert after["simulated_time"] == before["simulated_time"]


def test_metrics_json_is_renamed_last(tmp_path, monkeypatch):
    order = []
    real = os.replace
    monkeypatch.setattr("vehsim.run_dir.os.replace", lambda a, b: (order.append(os.path.basename(b)), real(a, b)))
    vehsim.run(_scenario(), tmp_path / "r")
    assert order[-1] == "metrics.json" and len(order) == 4


def test_a_signal_while_writing_waits_for_complete_outputs(tmp_path, monkeypatch):
    real = api.write_recording

    def write_and_get_terminated(*a, **k):
        os.kill(os.getpid(), signal.SIGTERM)    # deferred: the outputs are completed first
        return real(*a, **k)

    monkeypatch.setattr(api, "write_recording", write_and_get_terminated)
    with pytest.raises(RunInterrupted) as exc:
        vehsim.run(_scenario(), tmp_path / "r")
    assert exc.value.exit_code == 143 and exc.value.result is not None
    _assert_complete(tmp_path / "r")


def _terminal_signals():
    """In the child: SIGINT and SIGTERM as a terminal gives them. A suite started in the
    background (`cmd &` in a script, nohup) ignores SIGINT, the child inherits that, and
    vehsim rightly keeps an ignored signal ignored."""
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_DFL)


def _run_cli_and_signal(tmp_path, signum):
    """Start `vehsim run` in a subprocess, signal it once it is simulating, wait for it."""
    out = tmp_path / "r"
    proc = subprocess.Popen([sys.executable, "-m", "vehsim.cli", "run", "straight_coast", "--out", str(out),
                             "--duration", "600", "--quiet", "--set", "output.rrd=false"],
                            stderr=subprocess.PIPE, text=True, preexec_fn=_terminal_signals)
    # the lock file appears when the run directory is opened, just before the simulation
    deadline = time.monotonic() + 120
    while not (out / ".vehsim.lock").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(3.0)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err, out


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_sigint_and_sigterm_end_the_run_as_failed_and_write_it(tmp_path, signum, code):
    rc, err, out = _run_cli_and_signal(tmp_path, signum)
    assert rc == code, err
    assert "Traceback" not in err and f"interrupted by {signal.Signals(signum).name}" in err
    m = _assert_complete(out)
    assert m["status"] == "failed" and m["failure"]["cause"] == f"interrupted by {signal.Signals(signum).name}"
    t = pq.read_table(out / "timeseries.parquet").column("t").to_numpy()
    # stopped at the next ECU tick after the signal: the record ends at the failure time
    assert 0.0 <= t[-1] < 600.0 and abs(t[-1] - m["failure"]["time"]) < 0.02


def test_sigkill_while_writing_leaves_nothing_under_the_final_names(tmp_path):
    """Killed (SIGKILL: no handler runs) as soon as the first temporary output appears: the
    directory has no output under a final name, and the next run there clears the rest."""
    out = tmp_path / "r"
    proc = subprocess.Popen([sys.executable, "-m", "vehsim.cli", "run", "straight_coast", "--out", str(out),
                             "--duration", "60", "--quiet"], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None:
        if out.is_dir() and list(out.glob(".*.tmp")):
            proc.kill()
            break
        time.sleep(0.005)
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL, "the run finished before a temporary file was seen"
    assert not [p.name for p in out.iterdir() if not p.name.startswith(".")]
    vehsim.run(_scenario(), out)
    _assert_complete(out)


def test_run_interrupted_crosses_process_boundaries():
    """A sweep's worker raises it; the pool pickles it back to the parent."""
    import pickle
    exc = pickle.loads(pickle.dumps(RunInterrupted(signal.SIGTERM)))
    assert isinstance(exc, KeyboardInterrupt) and exc.exit_code == 143 and str(exc) == "interrupted by SIGTERM"
