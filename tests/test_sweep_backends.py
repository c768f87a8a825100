"""Where a sweep runs (vehsim.backends): the same rows whichever backend and --jobs.

References and tolerances:
* Rows: summary.csv of the same points and seed is the same, cell for cell (text as written),
  with jobs 1 and 2 and on a local Ray, apart from the wall-clock columns (real_time_factor,
  ecu_* compute times) and run_dir; the ok runs' timeseries.parquet are equal tables.
* Failures: a sample the road rejects (friction below 0) is a failed row with its cause on both
  backends; a run whose worker process is killed (SIGKILL) is a failed row saying so, and the
  other points of the sweep are still run and ok.
* Without Ray, --backend ray is exit 2 naming the flag and `pip install "vehsim[ray]"`,
  before anything runs.
The Ray tests share one local Ray session (2 CPUs) and skip when Ray is not installed.
"""

from __future__ import annotations

import csv
import os
import signal
import sys
from dataclasses import dataclass

import pyarrow.parquet as pq
import pytest

from conftest import SCENARIOS
from plugins_for_tests import TimedOptions, _Layer
from vehsim import study
from vehsim.backends import DIED, BackendOptions, start_ray
from vehsim.cli import main
from vehsim.ecu_api import ActuatorCommand, param

DLC = str(SCENARIOS / "dlc_72_mu0p8.toml")
# 4 samples of a 1 s double lane change on an inline road; with seed 0 sample 1 draws a
# friction of -0.22, which the road rejects
MC = ["--set", "duration=1.0", "--set", 'road={friction={base=0.8},height={kind="flat"}}',
      "--sample", "road.friction.base=uniform:-0.4:1.0", "--sample", "seed=integer:1:100000",
      "--samples", "4", "--seed", "0", "--quiet"]
KILLED = ["--grid", 'controller.name="passthrough","test_sweep_backends:KillsWorker"',
          "--set", "duration=0.5", "--set", "output.rrd=false", "--quiet"]


@dataclass(frozen=True, kw_only=True)
class KillOptions(TimedOptions):
    at: float = param(0.2, unit="s", lo=0.0, doc="when the controller kills its process")


class KillsWorker(_Layer):
    """Kills its own process with SIGKILL at ``at`` (a worker that dies: out of memory, a crash)."""

    Options = KillOptions

    def __init__(self, options: KillOptions = KillOptions()):
        self.rate_hz, self.at = options.rate_hz, options.at

    def update(self, t, sensors, inputs, upstream, demand):
        if t >= self.at:
            os.kill(os.getpid(), signal.SIGKILL)
        return ActuatorCommand(), {}


def _rows(out):
    """summary.csv without the wall-clock columns and run_dir."""
    rows = list(csv.DictReader((out / "summary.csv").open()))
    drop = {"run_dir", "real_time_factor"}
    return [{k: v for k, v in r.items() if k not in drop and not k.startswith("ecu_")} for r in rows]


def _same_runs(a, b):
    ra, rb = _rows(a), _rows(b)
    assert ra == rb
    for r, d in zip(ra, sorted(p for p in a.iterdir() if p.is_dir())):
        if r["status"] == "ok":
            assert pq.read_table(d / "timeseries.parquet").equals(pq.read_table(b / d.name / "timeseries.parquet"))


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The Monte Carlo sweep in this process (--jobs 1): the reference rows."""
    out = tmp_path_factory.mktemp("serial")
    assert main(["sweep", DLC, "--out", str(out), *MC]) == 1     # a failed sample: exit 1
    return out


def test_local_jobs_2_gives_the_rows_of_jobs_1(serial, tmp_path, monkeypatch):
    rows = _rows(serial)
    assert [r["status"] for r in rows] == ["ok", "failed", "ok", "ok"]
    assert "friction" in rows[1]["failure"] and float(rows[1]["road.friction.base"]) < 0
    assert all(float(r["max_abs_ay [m/s^2]"]) > 0.1 for r in rows if r["status"] == "ok")
    monkeypatch.setattr(study, "MAX_STUDY_RUNS", 2)
    assert main(["sweep", DLC, "--out", str(tmp_path), "--jobs", "2", *MC]) == 1
    _same_runs(serial, tmp_path)
    # study.rrd holds the first 2 recorded runs; the summary every row
    from test_rerun_log import read_rrd
    _, data, _ = read_rrd(tmp_path / study.STUDY_RRD)
    assert {e.split("/")[2] for e in data if e.startswith("/runs/")} == {"0000_sample", "0002_sample"}


def test_a_killed_worker_is_a_failed_row_local(tmp_path):
    assert main(["sweep", DLC, "--out", str(tmp_path), "--jobs", "2", *KILLED]) == 1
    rows = list(csv.DictReader((tmp_path / "summary.csv").open()))
    assert [r["status"] for r in rows] == ["ok", "failed"]
    assert rows[1]["failure"] == f"{DIED} (signal SIGKILL)"


def test_backend_ray_without_ray_is_a_clear_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)     # `import ray` raises ImportError
    assert main(["sweep", DLC, "--out", str(tmp_path / "s"), "--backend", "ray", *MC]) == 2
    err = capsys.readouterr().err
    assert "--backend" in err and 'pip install "vehsim[ray]"' in err
    assert not (tmp_path / "s").exists()
    assert main(["sweep", DLC, "--out", str(tmp_path / "s"), "--ray-address", "auto", *MC]) == 2
    assert "only with --backend ray" in capsys.readouterr().err
    assert main(["sweep", DLC, "--out", str(tmp_path / "s"), "--backend", "dask", *MC]) == 2
    assert "allowed: local, ray" in capsys.readouterr().err


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray", reason='Ray is not installed (pip install "vehsim[ray]")')
    start_ray(BackendOptions("ray", 2))
    yield ray
    ray.shutdown()


def test_ray_gives_the_rows_of_local(serial, local_ray, tmp_path):
    assert main(["sweep", DLC, "--out", str(tmp_path), "--backend", "ray", "--jobs", "2", *MC]) == 1
    _same_runs(serial, tmp_path)
    assert local_ray.is_initialized()     # a session the sweep did not open stays open


def test_a_killed_worker_is_a_failed_row_ray(local_ray, tmp_path):
    assert main(["sweep", DLC, "--out", str(tmp_path), "--backend", "ray", "--jobs", "2", *KILLED]) == 1
    rows = list(csv.DictReader((tmp_path / "summary.csv").open()))
    assert [r["status"] for r in rows] == ["ok", "failed"]
    assert rows[1]["failure"].startswith(DIED)
