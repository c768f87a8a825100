"""The ECU stack at run time: driver -> estimators (dependency order) -> controller layers.

On an ECU tick (a step where some plug-in is due) :meth:`EcuStack.tick` runs, in order, the
driver, each due estimator (writing its outputs to the estimate bus its consumers read), and
each due controller layer (each gets the latest output of the layer above, the first the
driver's demand); when the last layer ran, the new :class:`ActuatorCommand` is returned for
the actuators. Everything a plug-in returns is recorded when it updates and held in between
(``driver.*``, ``est.<id>.*``, ``ctrl.<id>.*``, ``cmd.*``), with each ECU plug-in's compute
time per update (``ecu.<id>.compute_us``, wall clock: the one kind of channel that differs
between two runs of the same scenario).

What a plug-in hands over is checked where it does: a demand or command must be finite and
its per-wheel arrays of shape (4,), an estimator's values its declared ones. A plug-in that
raises (anything, KeyboardInterrupt and SystemExit included), returns something else, hangs
past its ``call_timeout`` or has a rate it cannot run at stops the run with a
:class:`PluginError` naming it; the run is then a failed run that keeps what was recorded.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from vehsim.ecu_api import (SENSOR_GROUPS, ActuatorCommand, ChassisDemand, DriverDemand, Inputs,
                            PluginContext, SensorFrame, Signal)
from vehsim.ecu_config import rate_problem
from vehsim.errors import ConfigError
from vehsim.signal_log import SignalLog
from vehsim.watchdog import DEFAULT_CALL_TIMEOUT, CallTimeout, Watchdog

COMPUTE_CHANNEL = "compute_us"


class PluginError(RuntimeError):
    """A plug-in raised, or returned something other than it declared."""


def _layout(signals: tuple[Signal, ...]) -> tuple[tuple[str, ...], list[tuple[str, int, bool]]]:
    """Channel names and (signal, first column, per_wheel) of a declared signal list."""
    names: list[str] = []
    slots = []
    for s in signals:
        slots.append((s.name, len(names), s.per_wheel))
        names += s.channel_names()
    return tuple(names), slots


def _fill(row: np.ndarray, values, slots, who: str) -> None:
    """Write a plug-in's returned mapping into ``row`` by its declared layout."""
    if type(values) is not dict and not isinstance(values, Mapping):
        raise PluginError(f"{who} returned {type(values).__name__}, not a mapping {{name: value}} of "
                          f"its declared OUTPUTS and SIGNALS")
    try:
        if len(values) != len(slots):
            extra = sorted(set(values) - {n for n, _, _ in slots})
            raise PluginError(f"{who} returned undeclared values {extra} (declare them as OUTPUTS "
                              f"or SIGNALS)" if extra else f"{who} did not return all its declared values")
        for name, j, per_wheel in slots:
            if per_wheel:
                v = values[name]
                if np.shape(v) != (4,):
                    raise PluginError(f"{who} returned {name!r} of shape {np.shape(v)}: a per-wheel "
                                      f"signal is 4 values (fl fr rl rr)")
                row[j:j + 4] = v
            else:
                row[j] = values[name]
    except KeyError as exc:
        raise PluginError(f"{who} did not return {exc} (declared in its OUTPUTS or SIGNALS)") from None
    except (TypeError, ValueError) as exc:
        raise PluginError(f"{who} returned a value of the wrong shape or type: {exc}") from None


@dataclass
class _Unit:
    """One ECU plug-in in the stack with its recording and timing."""

    id: str
    plugin: object
    every: int
    log: SignalLog
    slots: list
    timing: SignalLog
    inputs: Inputs
    label: str
    fresh: np.ndarray       # sensor groups sampled since this plug-in's last update
    limit: int              # ns a call may take (its stage's call_timeout)
    accumulate: bool = True  # False when it runs at every tick: the tick's flags are its own

    def frame_for(self, frame: SensorFrame) -> SensorFrame:
        return frame_since_last_update(frame, self.fresh) if self.accumulate else frame


def frame_since_last_update(frame: SensorFrame, fresh_since: np.ndarray) -> SensorFrame:
    """``frame`` with ``fresh`` meaning "since this plug-in's previous update" (it differs from
    the tick's own flags when groups sampled at ticks the plug-in skipped); ``fresh_since``
    accumulates the flags of those ticks and is cleared."""
    np.logical_or(fresh_since, frame.fresh, out=fresh_since)
    if not np.array_equal(fresh_since, frame.fresh):
        fresh = fresh_since.copy()
        fresh.flags.writeable = False
        frame = dataclasses.replace(frame, fresh=fresh)
    fresh_since[:] = False
    return frame


# the per-wheel arrays of the outputs layers return, checked for shape (4,); a ChassisDemand's
# are torque bounds, not among its channels: infinite for none, never NaN
_BOUNDS = ("torque_min", "torque_max")
_WHEEL_ARRAYS = {ActuatorCommand: ("torque", "brake_pressure"), ChassisDemand: _BOUNDS}


def _every(rate_hz: float, dt: float) -> int:
    return max(int(round(1.0 / (rate_hz * dt))), 1)


def _plugin_failure(label: str, limit: int, exc: BaseException) -> BaseException:
    """What a plug-in call that raised ``exc`` raises: a PluginError naming the plug-in
    (``label``) for whatever its code raised, KeyboardInterrupt and SystemExit included, and
    for a call past ``limit`` [ns]; any other BaseException (the runner's own) as it is."""
    if isinstance(exc, CallTimeout):
        err = PluginError(f"{label}: no answer within {limit * 1e-9:g} s (call_timeout)")
        err.__suppress_context__ = True
        return err
    if not isinstance(exc, (Exception, KeyboardInterrupt, SystemExit)):
        return exc
    text = str(exc)
    err = PluginError(f"{type(exc).__name__} in {label}{': ' + text if text else ''}")
    err.__cause__ = exc
    return err


def _write_checked(output, row: np.ndarray, who: str) -> None:
    """``output.write(row)`` (a demand or command handed over to the next stage; ``row``
    starts with its channels), refused unless every channel is a finite number: a NaN would
    otherwise surface later as the plant's "bad acceleration", far from the plug-in that
    made it. Costs a sum, not a test per value, when all is well."""
    try:
        output.write(row)
    except (TypeError, ValueError) as exc:
        raise PluginError(f"{who} returned a {type(output).__name__} with a value that is not a "
                          f"number: {exc}") from None
    n = len(output.CHANNELS)
    total = sum(row.tolist() if len(row) == n else row[:n].tolist())
    if total - total != 0.0:        # a NaN or an Inf (or finite values overflowing the sum)
        for name, v in zip(output.CHANNELS, row[:n].tolist()):
            if not math.isfinite(v):
                kind = type(output).__name__
                raise PluginError(f"{who} returned {kind}.{name} = {v}: a {kind} must be finite")


def _is_wheel_array(v) -> bool:
    return (type(v) is np.ndarray and v.shape == (4,)) or np.shape(v) == (4,)


def _check_wheel_arrays(output, who: str) -> None:
    """The per-wheel arrays of a layer's output: shape (4,) (never broadcast), and torque
    bounds without NaN (they may be infinite: no bound)."""
    names = _WHEEL_ARRAYS.get(type(output), ())
    for name in names:
        if not _is_wheel_array(getattr(output, name)):
            v = getattr(output, name)
            raise PluginError(f"{who} returned {type(output).__name__}.{name} of shape {np.shape(v)}, "
                              f"not (4,) (fl fr rl rr)")
    if names is _BOUNDS:
        for name in names:
            v = getattr(output, name)
            try:
                bad = any(x != x for x in np.asarray(v, float).tolist())     # x != x: NaN
            except (TypeError, ValueError):
                bad = True
            if bad:
                raise PluginError(f"{who} returned {type(output).__name__}.{name} = {list(v)}: a bound "
                                  f"is a number or +-inf, never NaN")


class EcuStack:
    """The driver and the scenario's ECU stack, built fresh for one run by :meth:`reset`.

    Every call into plug-in code (building it, ``reset``, ``update``) is watched: whatever
    it raises (KeyboardInterrupt and SystemExit included) and a call still running after its
    stage's ``call_timeout`` become a :class:`PluginError` naming the plug-in, which the run
    turns into a failed run that keeps what was recorded. The watchdog (SIGALRM, main thread
    only: see :mod:`vehsim.watchdog`) runs from :meth:`reset` to :meth:`close`.
    """

    def __init__(self, scenario, dt: float, n_steps: int):
        self.scenario, self.dt, self.n_steps = scenario, dt, n_steps
        self._watch = Watchdog()
        # until reset() builds the stack: nothing due, nothing recorded
        self.driver = None
        self.driver_every = self.tick_every = 1
        self.driver_log = SignalLog("driver", DriverDemand.CHANNELS, 1)
        self.cmd_log = SignalLog("cmd", ActuatorCommand.CHANNELS, 1)
        self.estimators: list[tuple[_Unit, list[tuple[int | slice, int, bool]]]] = []
        self.layers: list[_Unit] = []
        self._outputs: list[object] = []
        self._contexts: list[tuple[str, int, object, PluginContext]] = []
        #: unit of every ECU-side channel this stack records (the channel contract's plug-in part)
        self.units: dict[str, str] = {f"driver.{n}": u for n, u in zip(DriverDemand.CHANNELS, DriverDemand.UNITS)}
        self.units |= {f"cmd.{n}": u for n, u in zip(ActuatorCommand.CHANNELS, ActuatorCommand.UNITS)}
        self.demand = DriverDemand()
        self.command = ActuatorCommand()
        self._compute: dict[str, tuple[int, float, float]] = {}   # dropped rows: count, sum, max [us]
        self._driver_ns, self._driver_updates = 0, 0     # the driver's compute time (not recorded)

    def reset(self) -> None:
        """Build every plug-in fresh and reset it with its context. A PluginError names the
        plug-in that raised, hung or has a rate it cannot run at; a ConfigError is a
        plug-in's own options check (a replay driver's trace file)."""
        self._watch.start()
        try:
            self._build()
            for label, limit, plugin, ctx in self._contexts:
                self._call(f"{label} reset", limit, plugin.reset, ctx)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """End the watch (stop the watchdog, restore the SIGALRM handler); idempotent."""
        self._watch.stop()

    def _create(self, label: str, limit: int, make):
        """A plug-in built by ``make()`` (watched) and its period in physics steps."""
        try:
            plugin = self._call(f"{label} build", limit, make)
        except PluginError as exc:
            if isinstance(exc.__cause__, ConfigError):     # its own options check: bad input
                raise exc.__cause__ from None
            raise
        if not hasattr(plugin, "rate_hz"):
            raise PluginError(f"{label} has no rate_hz (its update rate [Hz])")
        problem = rate_problem(plugin.rate_hz, self.dt)
        if problem:
            raise PluginError(f"{label}: rate_hz = {plugin.rate_hz!r}: {problem}")
        return plugin, _every(plugin.rate_hz, self.dt)

    def _build(self) -> None:
        scenario, dt, n_steps = self.scenario, self.dt, self.n_steps
        stack = scenario.stack
        spec = scenario.file.driver
        self._driver_label = f"driver '{spec.name}'"
        # the [driver] table has no call_timeout of its own (yet): the default
        self._driver_limit = int(getattr(spec, "call_timeout", DEFAULT_CALL_TIMEOUT) * 1e9)
        self.driver, self.driver_every = self._create(self._driver_label, self._driver_limit,
                                                      scenario.driver)
        self.driver_log = SignalLog("driver", DriverDemand.CHANNELS, n_steps // self.driver_every + 2)
        self._driver_fresh = np.zeros(len(SENSOR_GROUPS), bool)
        seed = scenario.file.seed
        # Each plug-in gets its own copy of the course: none can change another's.
        self._contexts = [(self._driver_label, self._driver_limit, self.driver,
                           PluginContext(scenario.driver_calibration, self.driver_every * dt, seed,
                                         scenario.track(), "driver"))]
        # The estimate bus: every estimator output in one vector, read by consumers' Inputs.
        where, size = {}, 0
        for stage in stack.estimators:
            for s in stage.cls.OUTPUTS:
                where[(stage.id, s.name)] = slice(size, size + 4) if s.per_wheel else size
                size += s.size
        self.bus = np.full(size, math.nan)
        self.estimators, self.layers, self._outputs = [], [], []
        last_layer = stack.controllers[-1] if stack.controllers else None
        for stage in stack.estimators + stack.controllers:
            unit = self._unit(stage, scenario.source, where, n_steps, stage is last_layer)
            self._contexts.append((unit.label, unit.limit, unit.plugin, PluginContext(
                scenario.calibration, unit.every * dt, seed, scenario.track(), stage.id)))
            if stage.kind == "estimator":
                bus_slots = [(where[(stage.id, s.name)], j, s.per_wheel)
                             for s, (_, j, _) in zip(stage.cls.OUTPUTS, unit.slots)]
                self.estimators.append((unit, bus_slots))
            else:
                self.layers.append(unit)
                self._outputs.append(None)
        self.cmd_log = SignalLog("cmd", ActuatorCommand.CHANNELS,
                                 n_steps // self.layers[-1].every + 2 if self.layers else 1)
        everies = [self.driver_every] + [u.every for u, _ in self.estimators] + [u.every for u in self.layers]
        self.tick_every = math.gcd(*everies)
        for unit in [u for u, _ in self.estimators] + self.layers:
            unit.accumulate = unit.every != self.tick_every
        self._driver_accumulates = self.driver_every != self.tick_every

    def _unit(self, stage, source, where: dict, n_steps: int, last: bool) -> _Unit:
        """A fresh plug-in of ``stage`` with its recording (declared outputs and signals; a
        layer above the last also records its output), timing and inputs on the bus."""
        label = f"{stage.kind} '{stage.id}' ({stage.name})"
        limit = int(stage.call_timeout * 1e9)
        plugin, every = self._create(label, limit, lambda: stage.create(source))
        signals = tuple(getattr(plugin, "OUTPUTS", ())) + tuple(getattr(plugin, "SIGNALS", ()))
        if stage.kind == "controller" and not last:
            produced = stage.cls.PRODUCES
            signals = tuple(Signal(n, u, f"output ({produced.__name__})")
                            for n, u in zip(produced.CHANNELS, produced.UNITS)) + signals
        prefix = ("est." if stage.kind == "estimator" else "ctrl.") + stage.id
        names, slots = _layout(signals)
        self.units |= {f"{prefix}.{c}": sig.unit for sig in signals for c in sig.channel_names()}
        self.units[f"ecu.{stage.id}.{COMPUTE_CHANNEL}"] = "us"
        capacity = n_steps // every + 2      # a chunk's updates and the one held over
        inputs = Inputs(self.bus, {name: where[ref] for name, ref in stage.bindings.items()})
        return _Unit(stage.id, plugin, every, SignalLog(prefix, names, capacity), slots,
                     SignalLog(f"ecu.{stage.id}", (COMPUTE_CHANNEL,), capacity), inputs,
                     label, np.zeros(len(SENSOR_GROUPS), bool), limit)

    def tick(self, k: int, frame: SensorFrame) -> ActuatorCommand | None:
        """Run every plug-in due at step ``k``; the new command if the last layer ran."""
        t = k * self.dt
        if k % self.driver_every == 0:
            own = frame_since_last_update(frame, self._driver_fresh) if self._driver_accumulates else frame
            t0 = time.perf_counter_ns()
            demand = self._call(self._driver_label, self._driver_limit, self.driver.update, t, own)
            self._driver_ns += time.perf_counter_ns() - t0
            self._driver_updates += 1
            if not isinstance(demand, DriverDemand):
                raise PluginError(f"{self._driver_label} returned {type(demand).__name__}, not a DriverDemand")
            _write_checked(demand, self.driver_log.row, self._driver_label)
            self.demand = demand
            self.driver_log.commit(k)
        else:
            np.logical_or(self._driver_fresh, frame.fresh, out=self._driver_fresh)
        for unit, bus_slots in self.estimators:
            if k % unit.every:
                np.logical_or(unit.fresh, frame.fresh, out=unit.fresh)
                continue
            values = self._timed(unit, k, t, unit.frame_for(frame), unit.inputs, self.command)
            row = unit.log.row
            _fill(row, values, unit.slots, unit.label)
            for where, j, per_wheel in bus_slots:
                self.bus[where] = row[j:j + 4] if per_wheel else row[j]
            unit.log.commit(k)
        new_command = None
        upstream = self.demand
        last = len(self.layers) - 1
        for i, unit in enumerate(self.layers):
            if k % unit.every:
                np.logical_or(unit.fresh, frame.fresh, out=unit.fresh)
            else:
                result = self._timed(unit, k, t, unit.frame_for(frame), unit.inputs, upstream, self.demand)
                output = self._layer_result(unit, result, i == last, k)
                self._outputs[i] = output
                if i == last:
                    new_command = output
            upstream = self._outputs[i]
        if new_command is not None:
            self.command = new_command
            self.cmd_log.commit(k)       # its row was written (and checked) by _layer_result
        return new_command

    def _call(self, label: str, limit: int, fn, *args):
        """``fn(*args)``, a call into plug-in code, watched (:func:`_plugin_failure`)."""
        w = self._watch
        w.deadline = time.perf_counter_ns() + limit
        try:
            result = fn(*args)
            w.deadline = 0      # inside the try: a timeout raised on the way out still counts
        except BaseException as exc:  # noqa: BLE001 (plug-in code: every failure is the plug-in's)
            w.deadline = 0
            raise _plugin_failure(label, limit, exc)
        return result

    def _timed(self, unit: _Unit, k: int, *args):
        """``unit.plugin.update(*args)``, watched as :meth:`_call` is (inline: the hot path),
        its compute time recorded."""
        w = self._watch
        t0 = time.perf_counter_ns()
        w.deadline = t0 + unit.limit
        try:
            result = unit.plugin.update(*args)
            w.deadline = 0
        except BaseException as exc:  # noqa: BLE001
            w.deadline = 0
            raise _plugin_failure(unit.label, unit.limit, exc)
        unit.timing.row[0] = (time.perf_counter_ns() - t0) * 1e-3
        unit.timing.commit(k)
        return result

    def _layer_result(self, unit: _Unit, result, last: bool, k: int):
        """Check a layer's (output, log), record both (the last layer's output is cmd.*)."""
        try:
            output, log = result
        except (TypeError, ValueError):
            raise PluginError(f"{unit.label} must return (output, internal log), got "
                              f"{type(result).__name__}") from None
        produces = type(unit.plugin).PRODUCES
        if not isinstance(output, produces):
            raise PluginError(f"{unit.label} returned {type(output).__name__}, declared {produces.__name__}")
        _check_wheel_arrays(output, unit.label)
        row = unit.log.row
        if last:
            _write_checked(output, self.cmd_log.row, unit.label)
            _fill(row, log, unit.slots, unit.label)
        else:
            n_out = len(produces.CHANNELS)
            _write_checked(output, row, unit.label)
            _fill(row[n_out:], log, [(n, j - n_out, w) for n, j, w in unit.slots[n_out:]], unit.label)
        unit.log.commit(k)
        return output

    def logs(self) -> list[SignalLog]:
        """Every SignalLog the stack records into, in channel order (a remote ECU sends their
        rows: :mod:`vehsim.ecu_server`)."""
        units = [u for u, _ in self.estimators] + self.layers
        return [self.driver_log, *(u.log for u in units), self.cmd_log, *(u.timing for u in units)]

    def columns(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """Every recorded channel for steps start..stop-1."""
        out = {}
        for log in self.logs():
            out |= log.columns(start, stop)
        return out

    def drop_before(self, step: int) -> None:
        """Forget the rows steps from ``step`` on do not need (a long run's written chunk);
        the compute-time statistics keep counting them."""
        for log in self.logs():
            dropped = log.drop_before(step)
            if log.prefix.startswith("ecu."):
                self._compute[log.prefix] = self._compute_stats(log.prefix, dropped[:, 0])

    def _compute_stats(self, prefix: str, us: np.ndarray) -> tuple[int, float, float]:
        """Count, sum and max [us] of a plug-in's compute times: those already dropped
        (``_compute``) and ``us``."""
        n, total, peak = self._compute.get(prefix, (0, 0.0, -math.inf))
        if us.size:
            n, total, peak = n + us.size, total + float(us.sum()), max(peak, float(us.max()))
        return n, total, peak

    def driver_timing(self) -> dict:
        """The driver's rate, updates and mean compute time per update [us] (the harness's
        benchmark subtracts it: ``vehsim bench``)."""
        n = self._driver_updates
        return {"rate_hz": 1.0 / (self.driver_every * self.dt), "updates": n,
                "compute_us_mean": self._driver_ns * 1e-3 / n if n else math.nan}

    def timing(self) -> dict[str, dict]:
        """Per ECU plug-in: rate, updates, mean and max compute time per update [us]."""
        out = {}
        for unit in [u for u, _ in self.estimators] + self.layers:
            n, total, peak = self._compute_stats(unit.timing.prefix, unit.timing.rows[:, 0])
            out[unit.id] = {"rate_hz": 1.0 / (unit.every * self.dt), "updates": n,
                            "compute_us_mean": total / n if n else math.nan,
                            "compute_us_max": peak if n else math.nan}
        return out
