"""The ECU stack at run time: driver -> estimators (dependency order) -> controller layers.

On an ECU tick (a step where some plug-in is due) :meth:`EcuStack.tick` runs, in order, the
driver, each due estimator (writing its outputs to the estimate bus its consumers read), and
each due controller layer (each gets the latest output of the layer above, the first the
driver's demand); when the last layer ran, the new :class:`ActuatorCommand` is returned for
the actuators. Everything a plug-in returns is recorded when it updates and held in between
(``driver.*``, ``est.<id>.*``, ``ctrl.<id>.*``, ``cmd.*``), with each ECU plug-in's compute
time per update (``ecu.<id>.compute_us``, wall clock: the one kind of channel that differs
between two runs of the same scenario).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from vehsim.ecu_api import (SENSOR_GROUPS, ActuatorCommand, ChassisDemand, DriverDemand, Inputs,
                            PluginContext, SensorFrame, Signal)
from vehsim.signal_log import SignalLog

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


# the per-wheel arrays of the outputs layers return, checked for shape (4,)
_WHEEL_ARRAYS = {ActuatorCommand: ("torque", "brake_pressure"), ChassisDemand: ("torque_min", "torque_max")}


def _every(rate_hz: float, dt: float) -> int:
    return max(int(round(1.0 / (rate_hz * dt))), 1)


class EcuStack:
    """The driver and the scenario's ECU stack, instantiated fresh for one run."""

    def __init__(self, scenario, dt: float, n_steps: int):
        stack = scenario.stack
        self.dt = dt
        self.driver = scenario.driver()
        self.driver_every = _every(self.driver.rate_hz, dt)
        self.driver_log = SignalLog("driver", DriverDemand.CHANNELS, n_steps // self.driver_every + 2)
        self._driver_fresh = np.zeros(len(SENSOR_GROUPS), bool)
        self._driver_label = f"driver '{scenario.file.driver.name}'"
        seed = scenario.file.seed
        # Each plug-in gets its own copy of the course: none can change another's.
        self._contexts = [(self._driver_label, self.driver,
                           PluginContext(scenario.driver_calibration, self.driver_every * dt, seed,
                                         scenario.track(), "driver"))]
        # The estimate bus: every estimator output in one vector, read by consumers' Inputs.
        where, size = {}, 0
        for stage in stack.estimators:
            for s in stage.cls.OUTPUTS:
                where[(stage.id, s.name)] = slice(size, size + 4) if s.per_wheel else size
                size += s.size
        self.bus = np.full(size, math.nan)
        #: unit of every ECU-side channel this stack records (the channel contract's plug-in part)
        self.units: dict[str, str] = {f"driver.{n}": u for n, u in zip(DriverDemand.CHANNELS, DriverDemand.UNITS)}
        self.units |= {f"cmd.{n}": u for n, u in zip(ActuatorCommand.CHANNELS, ActuatorCommand.UNITS)}
        self.estimators: list[tuple[_Unit, list[tuple[int | slice, int, bool]]]] = []
        self.layers: list[_Unit] = []
        self._outputs: list[object] = []
        last_layer = stack.controllers[-1] if stack.controllers else None
        for stage in stack.estimators + stack.controllers:
            unit = self._unit(stage, scenario.source, where, n_steps, stage is last_layer)
            self._contexts.append((unit.label, unit.plugin, PluginContext(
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
        self.demand = DriverDemand()
        self.command = ActuatorCommand()
        self._compute: dict[str, tuple[int, float, float]] = {}   # dropped rows: count, sum, max [us]

    def reset(self) -> None:
        """Reset every plug-in with its context (a PluginError names the one that raised)."""
        for label, plugin, ctx in self._contexts:
            try:
                plugin.reset(ctx)
            except Exception as exc:
                raise PluginError(f"{type(exc).__name__} in {label} reset: {exc}") from exc

    def _unit(self, stage, source, where: dict, n_steps: int, last: bool) -> _Unit:
        """A fresh plug-in of ``stage`` with its recording (declared outputs and signals; a
        layer above the last also records its output), timing and inputs on the bus."""
        plugin = stage.create(source)
        every = _every(plugin.rate_hz, self.dt)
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
                     f"{stage.kind} '{stage.id}' ({stage.name})", np.zeros(len(SENSOR_GROUPS), bool))

    def tick(self, k: int, frame: SensorFrame) -> ActuatorCommand | None:
        """Run every plug-in due at step ``k``; the new command if the last layer ran."""
        t = k * self.dt
        if k % self.driver_every == 0:
            own = frame_since_last_update(frame, self._driver_fresh) if self._driver_accumulates else frame
            try:
                demand = self.driver.update(t, own)
            except Exception as exc:
                raise PluginError(f"{type(exc).__name__} in {self._driver_label}: {exc}") from exc
            if not isinstance(demand, DriverDemand):
                raise PluginError(f"{self._driver_label} returned {type(demand).__name__}, not a DriverDemand")
            self.demand = demand
            self.demand.write(self.driver_log.row)
            self.driver_log.commit(k)
        else:
            np.logical_or(self._driver_fresh, frame.fresh, out=self._driver_fresh)
        for unit, bus_slots in self.estimators:
            if k % unit.every:
                np.logical_or(unit.fresh, frame.fresh, out=unit.fresh)
                continue
            values = self._call(unit, k, unit.plugin.update, t, unit.frame_for(frame), unit.inputs,
                                self.command)
            row = unit.log.row
            _fill(row, values, unit.slots, unit.label)
            for where, j, per_wheel in bus_slots:
                self.bus[where] = row[j:j + 4] if per_wheel else row[j]
            unit.log.commit(k)
        new_command = None
        upstream = self.demand
        for i, unit in enumerate(self.layers):
            if k % unit.every:
                np.logical_or(unit.fresh, frame.fresh, out=unit.fresh)
            else:
                result = self._call(unit, k, unit.plugin.update, t, unit.frame_for(frame), unit.inputs,
                                    upstream, self.demand)
                output = self._layer_result(unit, result, i == len(self.layers) - 1, k)
                self._outputs[i] = output
                if i == len(self.layers) - 1:
                    new_command = output
            upstream = self._outputs[i]
        if new_command is not None:
            self.command = new_command
            new_command.write(self.cmd_log.row)
            self.cmd_log.commit(k)
        return new_command

    @staticmethod
    def _call(unit: _Unit, k: int, update, *args):
        """``update(*args)``, timed; any exception becomes a PluginError naming the plug-in."""
        t0 = time.perf_counter_ns()
        try:
            result = update(*args)
        except Exception as exc:
            raise PluginError(f"{type(exc).__name__} in {unit.label}: {exc}") from exc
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
        for name in _WHEEL_ARRAYS.get(produces, ()):
            if np.shape(getattr(output, name)) != (4,):
                raise PluginError(f"{unit.label} returned {produces.__name__}.{name} of shape "
                                  f"{np.shape(getattr(output, name))}, not (4,) (fl fr rl rr)")
        row = unit.log.row
        if last:
            _fill(row, log, unit.slots, unit.label)
        else:
            n_out = len(produces.CHANNELS)
            output.write(row)
            _fill(row[n_out:], log, [(n, j - n_out, w) for n, j, w in unit.slots[n_out:]], unit.label)
        unit.log.commit(k)
        return output

    def _logs(self) -> list[SignalLog]:
        units = [u for u, _ in self.estimators] + self.layers
        return [self.driver_log, *(u.log for u in units), self.cmd_log, *(u.timing for u in units)]

    def columns(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """Every recorded channel for steps start..stop-1."""
        out = {}
        for log in self._logs():
            out |= log.columns(start, stop)
        return out

    def drop_before(self, step: int) -> None:
        """Forget the rows steps from ``step`` on do not need (a long run's written chunk);
        the compute-time statistics keep counting them."""
        for log in self._logs():
            dropped = log.drop_before(step)
            if log.prefix.startswith("ecu.") and dropped.size:
                n, total, peak = self._compute.get(log.prefix, (0, 0.0, -math.inf))
                self._compute[log.prefix] = (n + dropped.shape[0], total + float(dropped.sum()),
                                             max(peak, float(dropped.max())))

    def timing(self) -> dict[str, dict]:
        """Per ECU plug-in: rate, updates, mean and max compute time per update [us]."""
        out = {}
        for unit in [u for u, _ in self.estimators] + self.layers:
            us = unit.timing.rows[:, 0]
            n, total, peak = self._compute.get(unit.timing.prefix, (0, 0.0, -math.inf))
            n, total = n + us.size, total + float(us.sum())
            peak = max(peak, float(us.max())) if us.size else peak
            out[unit.id] = {"rate_hz": 1.0 / (unit.every * self.dt), "updates": n,
                            "compute_us_mean": total / n if n else math.nan,
                            "compute_us_max": peak if n else math.nan}
        return out
