"""The ECU stack of a scenario: estimators and controller layers from TOML, resolved at load.

::

    [[estimators]]                 # run in dependency order
    id = "speed"                   # channel prefix est.speed.*; default: the plug-in name
    name = "kalman_speed"
    [[estimators]]
    id = "slip"
    name = "wheel_slip"
    inputs = { vx = "speed.vx" }   # input name -> "<estimator id>.<output>"

    [[controllers]]                # layers, top to bottom; the last produces the command
    name = "passthrough"
    call_timeout = 2.0             # s a call may take (default 10 s); then the run fails

A scenario may take its stack from a file shared by many (``stack = "speed_estimation"``:
``scenarios/stacks/<name>.toml`` or a path relative to the scenario), which holds the same
``[[estimators]]`` and ``[[controllers]]`` tables: one tuning for every case it runs.

An input left unbound binds to the only estimator with an output of that name; none (for a
required input) or several are load errors, as are cycles, unknown producers, unit or shape
mismatches and a controller chain whose types do not fit (the first layer takes the
driver's demand, each next one what the layer above produces, the last produces an
ActuatorCommand). An optional input set to ``false`` stays unbound: the plug-in keeps its
own default even where an estimator publishes that name. Each error names the file and the
field. Validation checks each plug-in's class, options and rate without building it: its
code runs in the run. The single ``[estimator]`` and ``[controller]`` tables of older
scenarios load as one-element lists.
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass, field
from pathlib import Path

from vehsim.config import from_mapping, load_toml, param
from vehsim.ecu_api import ActuatorCommand, DriverDemand, Input, Signal
from vehsim.errors import ConfigError
from vehsim.paths import SCENARIOS_DIR, is_file
from vehsim.plugins import create, plugin_class
from vehsim.watchdog import DEFAULT_CALL_TIMEOUT

_ID = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True, kw_only=True)
class StageSpec:
    """One ``[[estimators]]`` or ``[[controllers]]`` entry (also the legacy single tables)."""

    name: str = param(doc="registered plug-in name, or package.module:Class")
    id: str | None = param(None, doc="channel prefix (est.<id>.*, ctrl.<id>.*); default the name")
    options: dict = field(default_factory=dict)
    inputs: dict = field(default_factory=dict)
    call_timeout: float = param(DEFAULT_CALL_TIMEOUT, unit="s", lo=0.01, hi=86400.0,
                                doc="time limit of each call of the plug-in (build, reset, update): "
                                    "a call still running after it makes the run a failed one")


@dataclass(frozen=True)
class Stage:
    """A resolved stage: its plug-in class, options, and input bindings.

    ``bindings``: input name -> (producer id, output name). ``where``: the scenario field
    of the stage (``estimators[1]``), for messages.
    """

    kind: str
    id: str
    name: str
    cls: type
    options: dict
    bindings: dict[str, tuple[str, str]]
    where: str
    call_timeout: float = DEFAULT_CALL_TIMEOUT

    def create(self, source):
        return create(self.kind, self.name, self.options, source, f"{self.where}.options")


@dataclass(frozen=True)
class StackSpec:
    """The scenario's resolved ECU stack: estimators in dependency order, then the layers."""

    estimators: tuple[Stage, ...]
    controllers: tuple[Stage, ...]
    file: str | None = None      # the stack file it came from, if any

    def describe(self) -> dict:
        """For metrics.json: each stage's id, plug-in name, options and bindings."""
        def one(s: Stage) -> dict:
            return {"id": s.id, "name": s.name, "options": s.options,
                    "inputs": {k: f"{p}.{o}" for k, (p, o) in s.bindings.items()},
                    "call_timeout": s.call_timeout}
        return {"file": self.file, "estimators": [one(s) for s in self.estimators],
                "controllers": [one(s) for s in self.controllers]}


@dataclass(frozen=True, kw_only=True)
class StackFile:
    """A stack file: an ECU stack (``[[estimators]]``, ``[[controllers]]``) with its tuning."""

    description: str = ""
    estimators: tuple[StageSpec, ...] = ()
    controllers: tuple[StageSpec, ...] = ()


def stack_path(name: str, source) -> Path:
    """A stack file named in a scenario: a path (relative to the scenario), or a bundled one."""
    p = Path(name)
    if p.suffix == ".toml":
        cand = Path(source).parent / p if source is not None and not p.is_absolute() else p
        if is_file(cand):
            return cand
        if is_file(p):
            return p
    else:
        cand = SCENARIOS_DIR / "stacks" / f"{name}.toml"
        if is_file(cand):
            return cand
    known = ", ".join(sorted(q.stem for q in (SCENARIOS_DIR / "stacks").glob("*.toml")))
    raise ConfigError(source, "stack", name, f"stack file not found; bundled: {known or 'none'}")


def expand_stack(data: dict, source) -> dict:
    """``data`` with its ``stack = "..."`` replaced by the file's estimator and controller tables
    (validated against the file, so its errors name it). A scenario that names a stack file
    cannot also define its own [[estimators]] / [[controllers]] / [estimator] / [controller]."""
    if "stack" not in data:
        return data
    data = dict(data)
    name = data.pop("stack")
    if not isinstance(name, str):
        raise ConfigError(source, "stack", name, "a stack file name or .toml path")
    if is_default_controller(data.get("controller")):
        del data["controller"]          # [controller] name = "passthrough" only restates the default
    for key in ("estimators", "controllers", "estimator", "controller"):
        if key in data:
            raise ConfigError(source, key, data[key], f"the scenario takes its stack from '{name}': "
                              f"define the stages in the stack file, or remove 'stack'")
    path = stack_path(name, source)
    table = load_toml(path)
    from_mapping(StackFile, table, path)
    data["estimators"] = [dict(t) for t in table.get("estimators", [])]
    data["controllers"] = [dict(t) for t in table.get("controllers", [])]
    data["_stack_file"] = str(path)
    return data


def is_default_controller(table) -> bool:
    """A single [controller] table that only names the default, passthrough: it gives way to a
    stack file or [[controllers]] (24 bundled scenarios carry it)."""
    if isinstance(table, StageSpec):
        return table == StageSpec(name="passthrough")
    return isinstance(table, dict) and table == {"name": "passthrough"}


def default_id(name: str) -> str:
    """The id of a stage that gives none: its plug-in name (the class name, snake-cased, for
    an import path)."""
    if ":" in name:
        name = re.sub(r"(?<!^)(?=[A-Z])", "_", name.rsplit(":", 1)[1]).lower()
    return re.sub(r"[^a-z0-9_]", "_", name.lower())


def stage_tables(data_estimators, data_controllers, legacy_estimator, legacy_controller,
                 source) -> tuple[list[tuple[str, StageSpec]], list[tuple[str, StageSpec]]]:
    """(field, spec) lists of the scenario's estimators and controllers, legacy tables folded in."""
    if legacy_estimator is not None and data_estimators:
        raise ConfigError(source, "estimator", legacy_estimator.name,
                          "give either [estimator] or [[estimators]], not both")
    if legacy_controller is not None and data_controllers:
        if not is_default_controller(legacy_controller):
            raise ConfigError(source, "controller", legacy_controller.name,
                              "give either [controller] or [[controllers]], not both")
        legacy_controller = None
    est = [(f"estimators[{i}]", s) for i, s in enumerate(data_estimators)]
    if legacy_estimator is not None and legacy_estimator.name != "none":
        est = [("estimator", legacy_estimator)]
    ctl = [(f"controllers[{i}]", s) for i, s in enumerate(data_controllers)]
    if legacy_controller is not None:
        ctl = [] if legacy_controller.name == "none" else [("controller", legacy_controller)]
    elif not data_controllers:
        ctl = [("controllers[0]", StageSpec(name="passthrough"))]
    return est, ctl


def _outputs(cls) -> dict[str, Signal]:
    return {s.name: s for s in getattr(cls, "OUTPUTS", ())}


def _check_channels(kind: str, cls, where: str, source) -> None:
    """A plug-in class (its declarations checked by plugin_class) declares channel names that
    are unique."""
    names = [c for s in tuple(getattr(cls, "OUTPUTS", ())) + tuple(getattr(cls, "SIGNALS", ()))
             for c in s.channel_names()]
    if kind == "controller":
        names += list(cls.PRODUCES.CHANNELS)      # a layer above the last records its output
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(source, f"{where}.name", cls.__name__,
                          f"declares the channel name(s) {', '.join(twice)} twice (its outputs, "
                          f"signals and, for a layer, the channels of what it produces share one prefix)")


def _bind(stage_id: str, where: str, declared: tuple[Input, ...], table: dict,
          producers: dict[str, type], source) -> dict[str, tuple[str, str]]:
    """Input bindings of one stage: explicit from ``table``, else the only producer."""
    names = {i.name: i for i in declared}
    for key in table:
        if key not in names:
            raise ConfigError(source, f"{where}.inputs.{key}", table[key],
                              f"unknown input; this plug-in consumes: {', '.join(names) or 'nothing'}")
    out = {}
    for inp in declared:
        field_name = f"{where}.inputs.{inp.name}"
        if inp.name in table:
            ref = table[inp.name]
            if ref is False:
                if inp.optional:
                    continue
                raise ConfigError(source, field_name, ref, f"input '{inp.name}' is required: bind it as "
                                  f"\"<estimator id>.<output>\"")
            if not isinstance(ref, str) or "." not in ref:
                raise ConfigError(source, field_name, ref, 'a reference "<estimator id>.<output>"')
            pid, _, out_name = ref.partition(".")
            if pid == stage_id:
                raise ConfigError(source, field_name, ref, "an estimator cannot consume its own output")
            if pid not in producers:
                known = ", ".join(producers) or "none"
                raise ConfigError(source, field_name, ref, f"no estimator with id '{pid}'; estimators: {known}")
            outputs = _outputs(producers[pid])
            if out_name not in outputs:
                raise ConfigError(source, field_name, ref,
                                  f"estimator '{pid}' has no output '{out_name}'; it publishes: "
                                  f"{', '.join(outputs) or 'nothing'}")
        else:
            cands = [pid for pid, cls in producers.items() if pid != stage_id and inp.name in _outputs(cls)]
            if not cands:
                if inp.optional:
                    continue
                raise ConfigError(source, field_name, None,
                                  f"missing input '{inp.name}' [{inp.unit}]: no estimator publishes it; "
                                  f"add one, or bind it as \"<estimator id>.<output>\"")
            if len(cands) > 1:
                raise ConfigError(source, field_name, None,
                                  f"input '{inp.name}' is published by {', '.join(cands)}: bind one "
                                  f"as \"<estimator id>.{inp.name}\"")
            pid, out_name = cands[0], inp.name
        sig = _outputs(producers[pid])[out_name]
        if sig.per_wheel != inp.per_wheel or sig.unit != inp.unit:
            shape = lambda s: f"{'per-wheel ' if s.per_wheel else ''}[{s.unit}]"
            raise ConfigError(source, field_name, f"{pid}.{out_name}",
                              f"'{pid}.{out_name}' is {shape(sig)}, this input needs {shape(inp)}")
        out[inp.name] = (pid, out_name)
    return out


def _dependency_order(stages: list[Stage], source) -> list[Stage]:
    """Estimators sorted so that every producer runs before its consumers (stable)."""
    by_id = {s.id: s for s in stages}
    done: list[Stage] = []
    state: dict[str, int] = {}      # 1: on the current path, 2: placed

    def visit(s: Stage, path: list[str]) -> None:
        if state.get(s.id) == 2:
            return
        if state.get(s.id) == 1:
            cycle = " -> ".join(path[path.index(s.id):] + [s.id])
            raise ConfigError(source, f"{s.where}.inputs", cycle, "estimator inputs form a cycle")
        state[s.id] = 1
        for pid, _ in s.bindings.values():
            visit(by_id[pid], path + [s.id])
        state[s.id] = 2
        done.append(s)

    for s in stages:
        visit(s, [])
    return done


def _check_chain(layers: list[Stage], source) -> None:
    upstream: type = DriverDemand
    for s in layers:
        accepts = tuple(s.cls.ACCEPTS)
        if not any(issubclass(upstream, a) for a in accepts):
            raise ConfigError(source, f"{s.where}.name", s.name,
                              f"takes {' or '.join(a.__name__ for a in accepts)}, but the layer above "
                              f"produces {upstream.__name__} (order: driver -> upper controllers -> "
                              f"allocation -> command layers)")
        upstream = s.cls.PRODUCES
    if layers and not issubclass(upstream, ActuatorCommand):
        s = layers[-1]
        raise ConfigError(source, f"{s.where}.name", s.name,
                          f"the last controller layer must produce an ActuatorCommand, not "
                          f"{upstream.__name__}: add an allocation layer")


def resolve_stack(estimators: list[tuple[str, StageSpec]], controllers: list[tuple[str, StageSpec]],
                  source, stack_file: str | None = None) -> StackSpec:
    """Resolve and check the stack (plug-ins, ids, bindings, order, chain types)."""
    seen: dict[str, str] = {}
    classes = []
    for kind, entries in (("estimator", estimators), ("controller", controllers)):
        for where, spec in entries:
            cls = plugin_class(kind, spec.name, source, f"{where}.name")
            sid = spec.id if spec.id is not None else default_id(spec.name)
            if not _ID.match(sid):
                raise ConfigError(source, f"{where}.id", sid,
                                  "lower-case letters, digits and _, starting with a letter")
            if sid in seen:
                raise ConfigError(source, f"{where}.id", sid, f"already the id of {seen[sid]}")
            seen[sid] = where
            _check_channels(kind, cls, where, source)
            classes.append((kind, where, spec, sid, cls))
    producers = {sid: cls for kind, _, _, sid, cls in classes if kind == "estimator"}
    stages = {"estimator": [], "controller": []}
    for kind, where, spec, sid, cls in classes:
        bindings = _bind(sid, where, tuple(getattr(cls, "INPUTS", ())), spec.inputs, producers, source)
        stages[kind].append(Stage(kind, sid, spec.name, cls, dict(spec.options), bindings, where,
                                  spec.call_timeout))
    _check_chain(stages["controller"], source)
    return StackSpec(tuple(_dependency_order(stages["estimator"], source)), tuple(stages["controller"]),
                     stack_file)


def validate_options(stack: StackSpec, source, dt: float) -> None:
    """Check every stage's options and rate at load, without building it (its code runs in
    the run, where a failure is a failed run)."""
    for s in stack.estimators + stack.controllers:
        validate_plugin(s.kind, s.name, s.options, source, s.where, dt)


def validate_plugin(kind: str, name: str, options, source, where: str, dt: float):
    """The validated ``Options`` of plug-in ``name`` (``where``: its table, ``driver`` or
    ``estimators[1]``): a plug-in class (never anything else, and nothing is called but
    its options' checks), valid options, and a rate the physics step ``dt`` [s] divides."""
    cls = plugin_class(kind, name, source, f"{where}.name")
    opts = from_mapping(cls.Options, options, source, f"{where}.options")
    rate = getattr(opts, "rate_hz", None)
    problem = None if rate is None else rate_problem(rate, dt)
    if problem:
        raise ConfigError(source, f"{where}.options.rate_hz", rate, problem)
    return opts


def rate_problem(rate, dt: float) -> str | None:
    """Why ``rate`` [Hz] cannot be a plug-in's update rate with physics steps of ``dt`` [s]
    (None: it can): a number > 0 whose period 1 / (rate dt) steps is a whole number >= 1 (a
    plug-in runs every that many steps; a rate that would be rounded is an error, not a
    silent change)."""
    if isinstance(rate, bool) or not isinstance(rate, numbers.Real):
        return "rate_hz must be a number [Hz]"
    rate = float(rate)
    if not math.isfinite(rate) or rate <= 0.0:
        return f"rate_hz must be a finite number > 0 [Hz], at most {1.0 / dt:g} Hz"
    steps = 1.0 / (rate * dt)
    if steps < 1.0 - 1e-9 or abs(steps - round(steps)) > 1e-6 * steps:
        near = sorted({1.0 / (max(round(steps), 1) * dt), 1.0 / ((max(round(steps), 1) + 1) * dt)})
        return (f"the period must be a whole number of physics steps (plant.dt = {dt:g} s): "
                f"e.g. {' or '.join(f'{r:g}' for r in near)} Hz, at most {1.0 / dt:g} Hz")
    return None
