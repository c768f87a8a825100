"""Cost of the tyre-force EKF (seed 004) and seed 004's coupling claim.

    python benchmarks/tyre_force_estimation.py [--json] [--evaluations N]

* Microseconds per update of the EKF on the single-track and on the planar model (all
  variants of scenarios/stacks/tyre_forces_variants.toml in one daily-driving run), and the
  real-time factor of evoque_dlc_80 with the EKF stack against the same run without it.
* Seed 004 II: linking the estimator to the model "through memory ... results in a drastic
  speed-up (>10^3) compared to the standard file-based interaction ..., where data is
  constantly written to and read from .txt files". Measured here on the EKF's model
  evaluation, the transition of the 15 states one update evaluates (the state and its 14
  central-difference perturbations, one batched call):
    - in memory: the call in this process;
    - file exchange with a persistent model process: the inputs written to a .txt file, a
      separate process (this script with ``--serve``) polling for it, reading it, evaluating
      and writing the outputs to a .txt file that this process polls for and reads;
    - file exchange with a model process per evaluation (this script with ``--once``), the
      way a compiled simulation model is run in batch from files: a new process that starts,
      reads the inputs, evaluates, writes the outputs and exits; and the same process doing
      nothing but start and build its model (``--startup``), to show what that part costs.
  The persistent process is the like-for-like comparison of the exchange itself; the process
  per evaluation is dominated by start-up (interpreter, imports, model construction). Both
  sides poll for their file (yielding the CPU between looks). The ratios come from one run.

Everything in one process after warm-ups, so the ratios compare like with like on a machine
whose speed drifts between minutes.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from controllers.common.jacobian import DEFAULT_STEP  # noqa: E402
from controllers.estimators.state.estimation_model import (CF, CR, N_STATE, STATE_SCALE,  # noqa: E402
                                                           EstimationModel, transition)

DT = 0.01
INPUT = np.array([0.02, 20.0, 0.3, 1.5, 0.0, 0.0, 1.0])   # delta [rad], v [m/s], ax, ay [m/s^2], delta_r, mz_x [N m], mu


def evoque_model() -> EstimationModel:
    """The single-track model on evoque_ev's nominal calibration (what the ECU runs)."""
    from vehsim.calibration import MagicFormulaTyre, calibration_of, load_vehicle, resolve_tyre
    vehicle = load_vehicle("evoque_ev")
    cal = calibration_of(vehicle, MagicFormulaTyre.from_tir(resolve_tyre(vehicle.wheel.tyre, vehicle.source)))
    return EstimationModel.from_calibration("single_track", cal)


def perturbed_states() -> np.ndarray:
    """The 15 states one update evaluates: x and x +- h e_j (jacobian.central_difference)."""
    x = np.zeros(N_STATE)
    x[:3] = 0.1, 0.2, 0.01
    x[CF], x[CR] = 1.9e5, 2.1e5
    steps = np.diag(DEFAULT_STEP * np.maximum(np.abs(x), STATE_SCALE))
    return np.concatenate([x[None], x + steps, x - steps])


def evaluate_file(model: EstimationModel, src: Path, dst: Path) -> None:
    """Read the states and input from ``src`` (.txt) and remove it, then write the next states
    to ``dst`` (the next input can only come after ``dst``, so it is never the one removed)."""
    data = np.loadtxt(src, ndmin=2)
    src.unlink()
    tmp = dst.with_suffix(".tmp")
    np.savetxt(tmp, transition(data[1:], data[0, :INPUT.size], model, DT))
    os.replace(tmp, dst)                     # the reader never sees a half-written file


def _write_inputs(path: Path, states: np.ndarray) -> None:
    rows = np.zeros((states.shape[0] + 1, N_STATE))
    rows[0, :INPUT.size] = INPUT
    rows[1:] = states
    tmp = path.with_suffix(".tmp")
    np.savetxt(tmp, rows)
    os.replace(tmp, path)


def _wait_for(path: Path, proc: subprocess.Popen | None = None, timeout: float = 60.0) -> None:
    end = time.perf_counter() + timeout
    while not path.exists():
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"the model process exited with {proc.returncode}")
        if time.perf_counter() > end:
            raise TimeoutError(f"no {path.name} after {timeout} s")
        time.sleep(0)                          # yield the CPU to the other side


def serve(folder: Path, idle_timeout: float = 60.0) -> int:
    """The persistent model process: evaluate every ``in.txt`` that appears until ``stop``,
    its parent is gone or nothing came for ``idle_timeout`` [s]."""
    model = evoque_model()
    parent = os.getppid()
    src, stop = folder / "in.txt", folder / "stop"
    last = time.perf_counter()
    while not stop.exists() and os.getppid() == parent and time.perf_counter() - last < idle_timeout:
        if src.exists():
            evaluate_file(model, src, folder / "out.txt")
            last = time.perf_counter()
        time.sleep(0)
    return 0


def coupling(evaluations: int, once_evaluations: int) -> dict:
    model = evoque_model()
    states = perturbed_states()
    expected = transition(states, INPUT, model, DT)
    for _ in range(100):
        transition(states, INPUT, model, DT)                      # warm-up
    t0 = time.perf_counter()
    for _ in range(evaluations):
        transition(states, INPUT, model, DT)
    memory = (time.perf_counter() - t0) / evaluations
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        src, dst = folder / "in.txt", folder / "out.txt"
        proc = subprocess.Popen([sys.executable, __file__, "--serve", str(folder)])
        try:
            def round_trip():
                _write_inputs(src, states)
                _wait_for(dst, proc)
                out = np.loadtxt(dst, ndmin=2)
                dst.unlink()
                return out
            got = round_trip()                                     # warm-up: the server's imports
            t0 = time.perf_counter()
            for _ in range(evaluations):
                round_trip()
            persistent = (time.perf_counter() - t0) / evaluations
        finally:
            (folder / "stop").touch()
            proc.wait(timeout=30)
        t0 = time.perf_counter()
        for _ in range(once_evaluations):
            _write_inputs(src, states)
            subprocess.run([sys.executable, __file__, "--once", str(src), str(dst)], check=True)
            np.loadtxt(dst, ndmin=2)
            dst.unlink()
        once = (time.perf_counter() - t0) / once_evaluations
        t0 = time.perf_counter()
        for _ in range(once_evaluations):
            subprocess.run([sys.executable, __file__, "--startup"], check=True)
        startup = (time.perf_counter() - t0) / once_evaluations
    return {"in_memory_us": memory * 1e6, "file_persistent_process_us": persistent * 1e6,
            "file_process_per_evaluation_us": once * 1e6, "process_startup_us": startup * 1e6,
            "ratio_persistent_process": persistent / memory, "ratio_process_per_evaluation": once / memory,
            "file_result_max_abs_difference": float(np.max(np.abs(got - expected)))}


def ekf_costs() -> dict:
    import vehsim
    from vehsim.bench import update_cost
    from vehsim.paths import SCENARIOS_DIR
    res = vehsim.run(vehsim.load_scenario(SCENARIOS_DIR / "evoque_daily_driving.toml", stack="tyre_forces_variants",
                                          duration=20.0, **{"output.rrd": False}))
    out = {pid: update_cost(res, pid) for pid in ("ekf", "planar")}
    from vehsim.config import load_toml
    from vehsim.scenario import scenario_from_dict
    rtf = {}
    path = SCENARIOS_DIR / "evoque_dlc_80.toml"
    without = {k: v for k, v in load_toml(path).items() if k != "stack"}    # the passthrough default
    for label, sc in (("passthrough", scenario_from_dict(without, path, **{"output.rrd": False})),
                      ("tyre-force EKF", vehsim.load_scenario(path, **{"output.rrd": False}))):
        vehsim.run(sc)                                            # warm-up
        best = min((vehsim.run(sc) for _ in range(2)), key=lambda r: r.wall_time)
        rtf[label] = round(float(best["t"][-1]) / best.wall_time, 1)
    return {"us_per_update": out, "evoque_dlc_80_real_time_factor": rtf}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--evaluations", type=int, default=300, help="timed evaluations (in memory, persistent file)")
    ap.add_argument("--once-evaluations", type=int, default=5, help="timed evaluations with a process each")
    ap.add_argument("--serve", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--once", type=Path, nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--startup", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.serve:
        return serve(args.serve)
    if args.startup:
        evoque_model()
        return 0
    if args.once:
        evaluate_file(evoque_model(), *args.once)
        return 0
    out = {"coupling": coupling(args.evaluations, args.once_evaluations), **ekf_costs()}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    c = out["coupling"]
    print("seed 004 coupling: one model evaluation (15 states, one EKF update's transition):")
    print(f"  in memory                           {c['in_memory_us']:12.1f} us")
    print(f"  .txt exchange, persistent process   {c['file_persistent_process_us']:12.1f} us"
          f"  ({c['ratio_persistent_process']:.0f}x)")
    print(f"  .txt exchange, process per call     {c['file_process_per_evaluation_us']:12.1f} us"
          f"  ({c['ratio_process_per_evaluation']:.0f}x)")
    print(f"  of which the process start-up       {c['process_startup_us']:12.1f} us"
          "  (interpreter, imports, model)")
    print(f"  (file results equal the in-memory ones to {c['file_result_max_abs_difference']:.1e})")
    print("tyre-force EKF, us per update (evoque_daily_driving, 100 Hz):")
    for pid, v in out["us_per_update"].items():
        print(f"  {pid:8s} mean {v['mean_us']:8.1f}  median {v['median_us']:8.1f}")
    print("real-time factor of evoque_dlc_80 (9 s, 1 kHz physics):")
    for label, v in out["evoque_dlc_80_real_time_factor"].items():
        print(f"  {label:16s} {v:6.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
