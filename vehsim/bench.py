"""``vehsim bench``: the plant's cost per physics step against bare MuJoCo, and a whole run.

Both step costs are measured in one process on the same compiled model: ``bare`` steps the
MjModel with no callback and no tyre, road or actuator work (the start state's tyre forces
held constant in ``xfrc_applied``, so the bare car is loaded like the real one and MuJoCo
solves the same constraints); ``plant`` is the full plant step (tyres, road, aero,
actuators and recording in the compiled passive callback), both in MuJoCo's own multi-step
loop as a run uses them
(MuJoCo step + tyre/road/aero callback + actuator and recording kernel). They alternate in
rounds and the medians are reported, so machine load affects both alike. The real-time
factor is a whole run of the scenario (plug-ins, sensors and 1 kHz recording included,
files not written) divided into its simulated time. The plant step is also measured with each
tyre model (steady MF, transient MF, Dahl, LuGre lumped and distributed), as a ratio to the
steady Magic Formula.

The ECU part runs a scenario with a full stack (default ``speed_estimation_braking``: three
speed estimators, a slip estimator and the controller) and reports each plug-in's compute
time per update as recorded in the run (median and mean, us) with that run's real-time
factor, and the fuzzy inference two ways: simpful called live against the tabulated rule
surface (``controllers.common.fuzzy``), per call.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from controllers.common.fuzzy import RuleSurface, infer, simpful_system
from controllers.estimators.speed.fuzzy import FuzzySpeedOptions, designs
from vehsim import channels as ch
from vehsim.api import run
from vehsim.plant import Plant, attached
from vehsim.scenario import load_scenario
from vehsim.tyre.models import TYRE_MODELS, TyreChoice, resolve_tyre_model


def _per_step_us(fn, steps: int) -> float:
    t0 = time.perf_counter()
    fn(steps)
    return (time.perf_counter() - t0) / steps * 1e6


def bench(scenario_path: Path, duration: float = 20.0, steps: int = 20000, rounds: int = 5) -> dict:
    sc = load_scenario(scenario_path, duration=duration)
    f = sc.file
    # One plant per tyre model (the scenario's own first), measured in the same rounds.
    models = [sc.tyre_model.name] + [m for m in TYRE_MODELS if m != sc.tyre_model.name]
    plants = {m: Plant(sc.vehicle, sc.tyre, sc.road, dt=f.plant.dt, faults=sc.faults,
                       use_mode=f.plant.tyre_use_mode,
                       tyre_model=resolve_tyre_model(TyreChoice(model=m), tyre=sc.tyre))
              for m in models}
    plant = plants[models[0]]
    init = f.initial.state()
    rec = np.zeros((steps, ch.N_TRUTH))
    bare = mujoco.MjData(plant.model)

    def stepper(p):
        def run(n):
            p.reset(init)
            with attached(p):
                p.advance(rec, n)
        return run

    plant.reset(init)
    start_qpos, start_qvel = plant.data.qpos.copy(), plant.data.qvel.copy()
    # The tyre forces of the start state, frozen: the bare car stays on its wheels with the
    # same constraint set as the plant (no suspension stops hit by a free-falling body).
    frozen = plant.data.xfrc_applied.copy()

    def run_bare(n):
        mujoco.mj_resetData(plant.model, bare)
        bare.qpos[:], bare.qvel[:] = start_qpos, start_qvel
        bare.xfrc_applied[:] = frozen
        mujoco.mj_step(plant.model, bare, n)

    runners = {m: stepper(p) for m, p in plants.items()}
    for warm in runners.values():
        warm(100)  # compile / warm caches
    per = max(steps // rounds, 100)
    bare_us, model_us = [], {m: [] for m in models}
    for _ in range(rounds):
        bare_us.append(_per_step_us(run_bare, per))
        for m, runner in runners.items():
            model_us[m].append(_per_step_us(runner, per))
    b = statistics.median(bare_us)
    per_model = {m: statistics.median(v) for m, v in model_us.items()}
    p = per_model[models[0]]

    res = run(sc)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run(sc, Path(tmp))
        with_files = time.perf_counter() - t0
    return {
        "scenario": sc.name,
        "model_nv": int(plant.model.nv),
        "bare_us_per_step": round(b, 3),
        "plant_us_per_step": round(p, 3),
        "step_ratio": round(p / b, 3),
        "run_simulated_s": duration,
        "run_wall_s": round(res.wall_time, 3),
        "real_time_factor": round(duration / res.wall_time, 1),
        "run_with_outputs_wall_s": round(with_files, 3),
        "tyre_model": models[0],
        "tyre_models_us_per_step": {m: round(v, 3) for m, v in per_model.items()},
        "tyre_models_ratio_to_mf": {m: round(v / per_model["mf"], 3) for m, v in per_model.items()},
    }


def per_call(fn, calls: int) -> float:
    """Mean wall time of ``fn()`` [us] over ``calls`` calls, after one warm call."""
    fn()
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - start) / calls * 1e6


def held_updates(x: np.ndarray) -> np.ndarray:
    """The samples of a channel held between a plug-in's updates: one per change."""
    return x[np.r_[True, np.diff(x) != 0] & np.isfinite(x)]


def tick_compute_us(res, period: float) -> np.ndarray:
    """The summed compute time of every ECU plug-in at each tick of ``period`` [s] in run
    ``res`` [us] (each plug-in's channel is held between its updates: sampled at the ticks,
    where plug-ins at that rate all updated)."""
    t = res["t"]
    at = np.flatnonzero(np.isclose(np.mod(t + 1e-9, period), 0.0, atol=1e-6))
    return sum(res[c][at] for c in res.channels if c.startswith("ecu.") and c.endswith(".compute_us"))


def update_cost(res, pid: str) -> dict:
    """ECU plug-in ``pid``'s compute time per update in run ``res`` [us]: the median over its
    updates (the recorded ``ecu.<pid>.compute_us`` is held between them: one sample per change)
    and the mean of the run's own count, and its rate [Hz]."""
    return {"median_us": round(float(np.median(held_updates(res[f"ecu.{pid}.compute_us"]))), 1),
            "mean_us": round(res.ecu_timing[pid]["compute_us_mean"], 1),
            "rate_hz": res.ecu_timing[pid]["rate_hz"]}


HARNESS_RATES = (1000.0, 10.0)   # Hz: plug-ins at every physics step, and nearly never


def _own_us(res) -> float:
    """The plug-ins' own compute time in run ``res`` [us]: the driver and every ECU plug-in."""
    total = res.driver_timing["compute_us_mean"] * res.driver_timing["updates"]
    return total + sum(t["compute_us_mean"] * t["updates"] for t in res.ecu_timing.values())


def harness_bench(scenario_path: Path | None = None, duration: float = 10.0, rounds: int = 3) -> dict:
    """The ECU harness's overhead per tick [us]: everything between two plug-in calls that is
    not a plug-in's own maths (the plant's one-step MuJoCo call, sensor sampling into a frame,
    the stack's checks and logs, applying the command).

    The scenario (default step_steer: the open-loop driver and the pass-through controller)
    runs with its driver and controller at 1 kHz (every physics step) and at 10 Hz, alternating
    in ``rounds``; from each run the plug-ins' own compute time (timed by the stack) is taken
    out. The difference per extra tick is the harness; the slow run's remaining time per step
    is the plant step as a run makes it (recording included), the ratio's denominator, from
    the same round so that the machine's drift affects both alike. Medians over the rounds."""
    from vehsim.paths import SCENARIOS_DIR

    path = scenario_path or SCENARIOS_DIR / "step_steer.toml"
    scenarios = [load_scenario(path, **{"duration": duration, "output.rrd": False,
                                        "driver.options.rate_hz": r, "controller.options.rate_hz": r})
                 for r in HARNESS_RATES]
    for sc in scenarios:
        run(sc)                          # warm: kernels, imports
    steps = int(round(duration / scenarios[0].file.plant.dt))
    harness, plant_step, own = [], [], []
    for _ in range(rounds):
        (fast, slow) = [run(sc) for sc in scenarios]
        ticks = [r.driver_timing["updates"] for r in (fast, slow)]
        rest = [r.wall_time * 1e6 - _own_us(r) for r in (fast, slow)]
        h = (rest[0] - rest[1]) / (ticks[0] - ticks[1])
        harness.append(h)
        plant_step.append((rest[1] - h * ticks[1]) / steps)
        own.append(_own_us(fast) / ticks[0])
    h, p = statistics.median(harness), statistics.median(plant_step)
    return {"ecu_tick_scenario": scenarios[0].name,
            "ecu_tick_us": round(h, 2),
            "ecu_tick_plant_step_us": round(p, 2),
            "ecu_tick_ratio": round(h / p, 3),
            "ecu_tick_plugins_us": round(statistics.median(own), 2)}


def recording_bench(scenario_path: Path | None = None, duration: float = 20.0, rounds: int = 5) -> dict:
    """What run.rrd costs a whole run (``vehsim.run`` with its outputs): the scenario (default
    step_steer, its driver and pass-through at 1 kHz) for ``duration`` s, with and without
    run.rrd in alternating rounds. The recording is written on a thread beside the Parquet
    files, so its cost is what it adds to the run's wall time beyond the simulation (each
    run's own simulation time taken out, so the machine's drift between runs cancels); its
    writer's own time (on that thread) is timed too. Medians over the rounds."""
    import vehsim.api as api
    from vehsim.paths import SCENARIOS_DIR

    path = scenario_path or SCENARIOS_DIR / "step_steer.toml"
    variants = [load_scenario(path, **{"duration": duration, "output.rrd": rrd}) for rrd in (True, False)]
    inner = api.write_recording
    spent: list[float] = []

    def timed(*a, **kw):
        t0 = time.perf_counter()
        try:
            return inner(*a, **kw)
        finally:
            spent.append(time.perf_counter() - t0)

    api.write_recording = timed
    added, walls = [], []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for sc in variants:
                run(sc, Path(tmp) / "warm")
            spent.clear()
            for k in range(rounds):
                outputs = []
                for i, sc in enumerate(variants):
                    t0 = time.perf_counter()
                    res = run(sc, Path(tmp) / f"r{k}_{i}")
                    wall = time.perf_counter() - t0
                    outputs.append(wall - res.wall_time)
                    if i == 0:
                        walls.append(wall)
                added.append(outputs[0] - outputs[1])
    finally:
        api.write_recording = inner
    cost, wall = statistics.median(added), statistics.median(walls)
    return {"rrd_scenario": f"{variants[0].name} {duration:g} s", "rrd_write_s": round(statistics.median(spent), 4),
            "rrd_added_s": round(cost, 4), "rrd_run_wall_s": round(wall, 3), "rrd_share_of_run": round(cost / wall, 4)}


def ecu_bench(scenario_path: Path, duration: float | None = None, calls: int = 300) -> dict:
    """Per-update compute time of each ECU plug-in in a run of ``scenario_path`` [us], the
    run's real-time factor, and the fuzzy inference cost per call, live against tabulated."""
    sc = load_scenario(scenario_path, **{"output.rrd": False, **({"duration": duration} if duration else {})})
    run(sc)                              # warm: kernels, rule surfaces, imports
    res = run(sc)
    per_update = {pid: update_cost(res, pid) for pid in res.ecu_timing}
    design = designs(FuzzySpeedOptions())[0]
    fs, surface = simpful_system(design), RuleSurface(design)
    xs = np.linspace(0.0, 0.08, calls)
    t0 = time.perf_counter()
    for x in xs:
        infer(fs, design, float(x), 1.0)
    live = (time.perf_counter() - t0) / calls * 1e6
    t0 = time.perf_counter()
    for x in xs:
        surface(float(x), 1.0)
    tab = (time.perf_counter() - t0) / calls * 1e6
    return harness_bench() | {"ecu_scenario": sc.name,
            "ecu_run_real_time_factor": round(res.channels["t"].size * sc.file.plant.dt / res.wall_time, 1),
            "ecu_us_per_update": per_update,
            "fuzzy_simpful_us_per_call": round(live, 1),
            "fuzzy_surface_us_per_call": round(tab, 2),
            "fuzzy_simpful_to_surface": round(live / tab, 1)}
