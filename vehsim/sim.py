"""The run loop: plant steps at 1 kHz, plug-ins at their own rates, everything recorded.

Timing: MuJoCo runs the physics steps between ECU ticks in its own loop; the plant records
the truth of step k (time t_k = k dt) as row k. On an ECU tick at step k the sensor suite
samples the recorded truth, then the driver, the estimators and the controller layers run
in that order (:class:`vehsim.ecu_loop.EcuStack`); the command acts on the actuators from
the next step (brake and steering, which are MuJoCo
constraints, one step later), so the ECU has one physics step of computation delay, as a
real one has at least one sample. The ``[ecu.link]`` model (:mod:`vehsim.link_model`) may
delay or lose commands: MuJoCo's loop then also stops at the step a delayed command arrives
at. The ECU stack may run in another process over UDP (:mod:`vehsim.ecu_remote`), in
lock-step bit-identical to in-process, or paced to the wall clock.

A run that diverges (NaN, runaway speed, rollover, CG on the ground), whose plug-in raises,
or that gets SIGINT / SIGTERM (:mod:`vehsim.interrupt`) stops there, is marked failed with
the time and cause, and keeps everything recorded so far.
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from vehsim import channels as ch
from vehsim.ecu_loop import EcuStack, PluginError
from vehsim.ecu_protocol import LinkError
from vehsim.interrupt import guarded
from vehsim.link_model import CommandLink
from vehsim.plant import BAD_QACC, OK, STATUS_TEXT, Plant, attached
from vehsim.recording import ColumnStore, chunk_steps
from vehsim.scenario import Scenario
from vehsim.sensors import SensorSuite
from vehsim.signal_log import SignalLog


ECU_COLUMNS_ALLOWANCE = 64   # channels the ECU stack may add, for the record's size estimate


@dataclass
class RunResult:
    """Channels (name -> numpy array), metrics, status and output paths of one run."""

    scenario: Scenario
    channels: dict[str, np.ndarray]
    status: str
    failure: dict | None
    wall_time: float
    metrics: dict = field(default_factory=dict)
    paths: dict[str, Path] = field(default_factory=dict)
    ecu_timing: dict[str, dict] = field(default_factory=dict)  # per ECU plug-in: compute time
    driver_timing: dict = field(default_factory=dict)          # the driver's (in-process runs)
    units: dict[str, str] = field(default_factory=dict)        # of the sensor.* / ECU-side channels
    link: dict = field(default_factory=dict)     # the ECU link's model, counts and round trips (if active)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name]

    def to_arrow(self):
        import pyarrow as pa    # heavy (0.3 s): loaded only when a table is asked for
        return pa.table(self.channels)

    def dataframe(self):
        """The channels as a pandas DataFrame (needs pandas installed)."""
        return self.to_arrow().to_pandas()


def simulate(scenario: Scenario, progress: bool = False, *, record: str = "auto",
             store_dir: Path | None = None, ecu: str = "inprocess", ecu_options=None) -> RunResult:
    """Run ``scenario``; see :func:`vehsim.run` for outputs.

    ``record``: where the channels go (:mod:`vehsim.recording`): ``"memory"``, ``"disk"``
    (streamed in chunks, flat memory) or ``"auto"`` (disk when the record would be large);
    ``store_dir``: the directory a streamed record's column store is made in. ``ecu``: where
    the ECU stack runs: ``"inprocess"``, or over UDP in another process, ``"udp"`` (a child
    server) or ``"udp://127.0.0.1:PORT"`` (:mod:`vehsim.ecu_remote`; ``ecu_options``: its
    :class:`vehsim.ecu_remote.RemoteOptions`).
    """
    f = scenario.file
    dt = f.plant.dt
    n = int(round(f.duration / dt))
    remote = ecu != "inprocess"
    if remote:
        from vehsim.ecu_remote import parse_endpoint
        parse_endpoint(ecu)      # a bad endpoint is bad input: before anything runs
    plant = Plant(scenario.vehicle, scenario.tyre, scenario.road, dt=dt,
                  imu_position=scenario.sensors.imu_position, stiff_suspension=f.plant.stiff_suspension,
                  faults=scenario.faults, use_mode=f.plant.tyre_use_mode, tyre_camber=f.plant.tyre_camber,
                  tyre_model=scenario.tyre_model)
    plant.reset(f.initial.state())
    sensors = SensorSuite(scenario.sensors, dt, f.seed)
    record = _Record.for_run(scenario, n, sensors, plant, record, store_dir)
    with guarded() as interrupt:
        stack = _ecu(scenario, dt, record.rows, ecu, ecu_options, interrupt)
        try:
            return _run(scenario, n, plant, sensors, record, stack, interrupt, progress)
        finally:
            if remote:
                stack.shutdown()     # BYE, and the child server stops


def _ecu(scenario, dt, rows, ecu, options, interrupt):
    if ecu == "inprocess":
        return EcuStack(scenario, dt, rows)
    from vehsim.ecu_remote import RemoteEcu
    return RemoteEcu(scenario, dt, rows, ecu, options, stop=lambda: interrupt.cause if interrupt.signum else None)


_FLOAT64 = np.dtype(np.float64)


def _wheel_values(v) -> np.ndarray:
    """A command's per-wheel values (shape (4,), checked by the ECU) as float64."""
    return v if type(v) is np.ndarray and v.dtype is _FLOAT64 else np.asarray(v, float)


def _apply(plant: Plant, command) -> None:
    """Set the actuators to an ActuatorCommand."""
    plant.command_axles(_wheel_values(command.torque), _wheel_values(command.brake_pressure),
                        float(command.steer_front), float(command.steer_rear))


def _run(scenario, n, plant, sensors, record, ecu, interrupt, progress) -> RunResult:
    f = scenario.file
    dt = f.plant.dt
    status, failure = "ok", None
    try:
        ecu.reset()
    except (PluginError, LinkError) as exc:  # a plug-in (or link) that cannot start: a failed run at t = 0
        status, failure = "failed", {"time": 0.0, "cause": str(exc)}
    tick = ecu.tick_every
    remote = not isinstance(ecu, EcuStack)
    realtime = remote and ecu.realtime
    spec = f.ecu.link
    # Real time: a reply must be received by the next ECU tick; the modelled delay follows it.
    link = CommandLink(spec, dt, f.seed, tick, record.rows, lambda c: _apply(plant, c),
                       record=remote or spec.modelled, deadline_steps=tick if realtime else None)
    # Load (or compile) the sensor kernel now, so the run's wall time measures simulation only.
    SensorSuite(scenario.sensors, dt, f.seed).sample(0, np.zeros((1, ch.N_TRUTH)), 0.0)
    sensor_log = SignalLog("sensor", tuple(sensors.names), record.rows // tick + 2)
    sources = [sensor_log, ecu, link]
    bar = None
    if progress:
        from tqdm import tqdm   # only with a progress bar
        bar = tqdm(total=round(f.duration, 3), unit="sim s", desc=scenario.name, leave=False)
    pace = None
    t0 = time.perf_counter()
    try:
        with attached(plant):
            if status == "ok":
                if realtime:
                    from vehsim.ecu_remote import RealTimePacer
                    gc.collect()        # what the set-up allocated is kept: no full collection mid-run
                    gc.freeze()
                    pace = RealTimePacer(dt, tick)
                status, failure = _loop(n, dt, plant, sensors, record, sensor_log, ecu, link, sources,
                                        interrupt, bar, pace)
    finally:
        ecu.close()     # ends the plug-in call watch (vehsim.watchdog)
    wall = time.perf_counter() - t0
    if bar is not None:
        bar.close()
    channels = record.finish(plant.rows_recorded, sources)
    stats = {}
    if link.record:
        # in-process the plant always waits for the ECU: lock-step whatever [ecu.link] mode says
        stats = {"transport": "inprocess", "mode": "lockstep"} | (ecu.stats() if remote else {}) | link.summary()
        stats |= pace.summary() if pace is not None else {}
    return RunResult(scenario, channels, status, failure, wall, ecu_timing=ecu.timing(),
                     driver_timing=ecu.driver_timing() if not remote else {},
                     units=sensors.units | ecu.units | link.units, link=stats)


def _loop(n, dt, plant, sensors, record, sensor_log, ecu, link, sources, interrupt, bar, pace):
    """Step the plant to ``n`` steps with the ECU in the loop; (status, failure)."""
    tick = ecu.tick_every
    # MuJoCo resets the state on a bad acceleration; this live struct counts those events.
    bad_qacc = plant.data.warning[mujoco.mjtWarning.mjWARN_BADQACC]
    # bound once: the loop body runs at every ECU tick (up to 1 kHz)
    advance, sample, log_frame, ecu_tick = plant.advance, sensors.sample, sensor_log.add, ecu.tick
    deliver, send, until_arrival = link.deliver, link.send, link.steps_until_arrival
    k = 0  # steps done
    while k < n:
        room = record.room(k)
        if not room:
            record.roll(k, sources)
            room = record.room(k)
        # MuJoCo runs the steps up to the next ECU tick (step k = m tick + 1) in its own loop,
        # or to the step a delayed command arrives at; in real time one step at a time.
        steps = 1 if pace is not None else min(1 if k == 0 else tick - (k - 1) % tick, n - k, room)
        steps = until_arrival(k, steps)
        code = advance(record.rec, steps)
        k += steps
        if code == OK and bad_qacc.number:
            code = BAD_QACC
        if code != OK:
            return "failed", {"time": plant.last_step * dt, "cause": STATUS_TEXT[code]}
        last = k - 1
        try:
            if pace is not None:
                pace.wait(last)
                for step, command in ecu.poll():
                    send(step, command, last)
            deliver(last)
            if last % tick:
                continue
            frame = sample(last, record.rec, ecu.demand.steering_wheel_angle, record.base)
            log_frame(last, sensors.values(frame))
            command = ecu_tick(last, frame)
        except (PluginError, LinkError) as exc:  # a plug-in (or the link) failed: stop, keep what was recorded
            return "failed", {"time": last * dt, "cause": str(exc)}
        if command is not None:
            send(last, command)
            deliver(last)
        if interrupt.signum:    # SIGINT / SIGTERM: stop here, keep the run (vehsim.interrupt)
            return "failed", {"time": last * dt, "cause": interrupt.cause}
        if bar is not None and last % 1000 < tick:
            bar.n = round(last * dt, 3)
            bar.refresh()
    return "ok", None


class _Record:
    """The truth rows of the run, or of its chunk in progress (``rec[j]``: step base + j),
    and the store finished chunks go to (None: the whole run is one chunk, in memory)."""

    def __init__(self, rows: int, keep: int, store: ColumnStore | None, plant: Plant):
        # Filled (not np.zeros) so the pages are mapped now, not by page faults inside the loop.
        self.rec = np.full((rows, ch.N_TRUTH), np.nan)
        self.rows, self.keep, self.store, self.plant = rows, keep, store, plant
        self.base = self.written = 0   # step in rec[0]; first step not yet in the store

    @classmethod
    def for_run(cls, scenario: Scenario, n: int, sensors: SensorSuite, plant: Plant, mode: str,
                store_dir: Path | None) -> _Record:
        n_columns = ch.N_TRUTH + len(sensors.names) + ECU_COLUMNS_ALLOWANCE
        chunk = chunk_steps(n, n_columns, scenario.file.plant.dt, mode)
        if chunk == n:
            return cls(n, 0, None, plant)
        store = ColumnStore.temporary(n, n_columns, store_dir, source=scenario.source,
                                      duration=scenario.file.duration)
        keep = min(sensors.lookback, n)     # rows before the chunk the sensors may still read (lags)
        return cls(chunk + keep, keep, store, plant)

    def room(self, k: int) -> int:
        """Steps from step ``k`` until the chunk is full."""
        return self.base + self.rows - k

    def roll(self, k: int, sources) -> None:
        """The chunk is full at step ``k``: hand it to the store, carry the rows sensors read."""
        self.store.append(_chunk(self.rec, self.base, self.written, k, sources))
        self.written = k
        self.rec[:self.keep] = self.rec[self.rows - self.keep:]
        self.base = k - self.keep
        self.plant.record_from(self.base)

    def finish(self, k_done: int, sources):
        """The run's channels (a dict, or the store with the last chunk in it)."""
        last = _chunk(self.rec, self.base, self.written, k_done, sources)
        if self.store is None:
            return last
        self.store.append(last)
        return self.store


def _chunk(rec: np.ndarray, base: int, start: int, stop: int, sources) -> dict[str, np.ndarray]:
    """The channels of steps start..stop-1 (``rec[j]``: step base + j) and of ``sources``
    (the sensor log, the ECU, the command link); they then forget the rows those steps needed."""
    rows = rec[start - base:stop - base]
    out = {name: rows[:, j].copy() for j, name in enumerate(ch.TRUTH_NAMES)}
    for source in sources:
        out |= source.columns(start, stop)
    for source in sources:
        source.drop_before(stop)
    return out
