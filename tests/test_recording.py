"""A long run streams its record to disk in chunks: the same channels as in memory, flat memory.

Reference: the in-memory run of the same scenario and seed (every column identical, bit for
bit, apart from the wall-clock ``ecu.*`` compute times), and for memory the peak resident
size of a short against a four times longer run."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim import recording
from vehsim.recording import ColumnStore, chunk_steps
from vehsim.sim import simulate


def _same_channels(a, b):
    assert list(a.channels) == list(b.channels)
    for name in a.channels:
        if not name.startswith("ecu."):
            np.testing.assert_array_equal(a.channels[name], b.channels[name], err_msg=name)


@pytest.mark.parametrize("scenario, duration", [("speed_estimation_launch", 3.0), ("dlc_72_mu0p8", 4.0)])
def test_a_streamed_run_records_exactly_what_memory_does(monkeypatch, scenario, duration):
    """Chunks of 0.37 s: boundaries fall between ECU ticks and inside the GNSS lag (the
    sensors read rows of the chunk before)."""
    monkeypatch.setattr(recording, "CHUNK_SECONDS", 0.37)
    sc = vehsim.load_scenario(SCENARIOS / f"{scenario}.toml", duration=duration)
    mem, disk = simulate(sc, record="memory"), simulate(sc, record="disk")
    assert isinstance(disk.channels, ColumnStore) and isinstance(mem.channels, dict)
    assert mem.status == disk.status == "ok"
    _same_channels(mem, disk)
    assert {k: v["updates"] for k, v in mem.ecu_timing.items()} == \
           {k: v["updates"] for k, v in disk.ecu_timing.items()}


def test_a_streamed_run_that_fails_keeps_its_record(monkeypatch):
    monkeypatch.setattr(recording, "CHUNK_SECONDS", 0.2)
    sc = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", duration=3.0, speed_kph=50.0,
                              **{"controller.name": "plugins_for_tests:NanTorque", "controller.options": {"at": 0.5}})
    mem, disk = simulate(sc, record="memory"), simulate(sc, record="disk")
    assert disk.status == "failed" and disk.failure == mem.failure
    _same_channels(mem, disk)


def test_streamed_outputs_equal_in_memory_outputs_and_leave_no_store(tmp_path, monkeypatch):
    monkeypatch.setattr(recording, "CHUNK_SECONDS", 0.5)
    monkeypatch.setattr("vehsim.output.DISK_ROWS_PER_GROUP", 700)     # several row groups
    sc = vehsim.load_scenario(SCENARIOS / "dlc_72_mu0p8.toml", duration=3.0)
    mem = vehsim.run(sc, tmp_path / "mem", record="memory")
    disk = vehsim.run(sc, tmp_path / "disk", record="disk")
    a, b = pq.read_table(tmp_path / "mem" / "timeseries.parquet"), pq.read_table(tmp_path / "disk" / "timeseries.parquet")
    assert a.equals(b) and pq.ParquetFile(tmp_path / "disk" / "timeseries.parquet").num_row_groups == 5
    ma = json.loads((tmp_path / "mem" / "metrics.json").read_text())["metrics"]
    mb = json.loads((tmp_path / "disk" / "metrics.json").read_text())["metrics"]
    assert {k: v for k, v in ma.items() if not k.startswith("ecu_")} == \
           {k: v for k, v in mb.items() if not k.startswith("ecu_")}
    assert not list((tmp_path / "disk").glob(".recording.*"))
    np.testing.assert_array_equal(disk["vx"], mem["vx"])       # now read from the Parquet file


def test_only_a_large_record_streams():
    assert chunk_steps(20_000, 200, 0.001) == 20_000                  # 32 MB: memory
    assert chunk_steps(3_600_000, 200, 0.001) == 30_000               # 5.8 GB: 30 s chunks
    assert chunk_steps(20_000, 200, 0.001, "disk") == 20_000 and chunk_steps(50_000, 200, 0.001, "disk") == 30_000


_PEAK = """
import sys, vehsim
from pathlib import Path
def scenario(duration):
    return vehsim.load_scenario(sys.argv[1], duration=duration, speed_kph=80.0, **{"output.rrd": False})
vehsim.run(scenario(0.1), sys.argv[3] + "_warm", record=sys.argv[4])   # imports, JIT: not the run's
Path("/proc/self/clear_refs").write_text("5")                         # reset the peak (VmHWM)
vehsim.run(scenario(float(sys.argv[2])), sys.argv[3], record=sys.argv[4])
status = dict(line.split(":", 1) for line in Path("/proc/self/status").read_text().splitlines())
print(status["VmHWM"].split()[0])      # kB
"""


def _peak_kb(tmp_path, duration, mode):
    out = subprocess.run([sys.executable, "-c", _PEAK, str(SCENARIOS / "straight_coast.toml"), str(duration),
                          str(tmp_path / f"{mode}{duration}"), mode], capture_output=True, text=True, check=True)
    return int(out.stdout.split()[-1])


def test_the_memory_of_a_streamed_run_does_not_grow_with_its_length(tmp_path):
    """60 s against 240 s of simulated time (Parquet and metrics; run.rrd is bounded apart, by
    its sample cap). In memory the peak grows by about 1.4 MB per simulated second (the
    record, its copies, the Parquet table). Streamed, the run loop's memory is flat (the soak
    benchmark: 0 MB over an hour); what still grows is the evaluation after the run, which
    holds a few whole channels at a time (about 8 kB per channel per simulated second). So:
    the streamed growth must stay below a fifth of the in-memory growth (measured: 41 MB
    against about 320 MB)."""
    short, long_ = _peak_kb(tmp_path, 60.0, "disk"), _peak_kb(tmp_path, 240.0, "disk")
    mem_long = _peak_kb(tmp_path, 240.0, "memory")
    assert mem_long - short > 150_000, (mem_long, short)       # the in-memory record does grow
    assert long_ - short < 0.2 * (mem_long - short), (short, long_, mem_long)


def test_a_long_runs_recording_rate_is_capped():
    from vehsim.output import MAX_RECORDING_SAMPLES, recording_rate
    assert recording_rate(np.arange(0, 20.0, 0.001), 200.0) == 200.0
    hour = np.arange(0, 3600.0, 0.001)
    assert recording_rate(hour, 200.0) == pytest.approx(MAX_RECORDING_SAMPLES / 3600.0, rel=1e-3)


def test_a_record_the_disk_cannot_hold_is_refused_before_the_run(tmp_path, monkeypatch):
    from collections import namedtuple

    from vehsim.errors import ConfigError
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr("vehsim.recording.shutil.disk_usage", lambda p: usage(10**9, 10**9 - 10**6, 10**6))
    monkeypatch.setattr(recording, "CHUNK_SECONDS", 1.0)
    sc = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", duration=5.0)
    with pytest.raises(ConfigError) as err:
        simulate(sc, record="disk", store_dir=tmp_path)
    assert err.value.field == "duration" and "GB on disk" in str(err.value)
