"""The replay test driver: steering (and optionally torque and brake) from a recorded trace."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehsim.config import from_mapping, param
from vehsim.drivers.speed_hold import SpeedHold, SpeedHoldOptions
from vehsim.ecu_api import DriverDemand, PluginContext, SensorFrame
from vehsim.errors import ConfigError, cut
from vehsim.paths import is_file


@dataclass(frozen=True, kw_only=True)
class ReplayOptions(SpeedHoldOptions):
    file: str = param(doc="CSV (t, steering_wheel_angle_deg[, torque, brake_pressure]) or a "
                          "run's timeseries.parquet (t, driver.steering_wheel_angle, ...)")
    time_offset: float = param(0.0, unit="s", doc="trace time = t - time_offset")
    scale: float = param(1.0, lo=-10.0, hi=10.0, doc="factor on the steering trace")
    replay_torque: bool = param(False, doc="add the trace's torque to the PI output")
    replay_brake: bool = param(False, doc="apply the trace's brake pressure")

    def trace_path(self, source) -> Path:
        """``file``, relative to the scenario file that names it when it is there."""
        path = Path(self.file)
        if not path.is_absolute() and source is not None and is_file(Path(source).parent / path):
            return Path(source).parent / path
        return path

    def validate(self, source, prefix):
        # the trace is input: a missing, corrupt or non-numeric file is found at load, not in the run
        _load_trace(self.trace_path(source), source, prefix)


def _numbers(column, source, where: str, path: Path, name: str) -> np.ndarray:
    """A trace column as float64; a column that does not hold numbers is a ConfigError."""
    try:
        return np.asarray(column, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(source, f"{where}.file", str(path), f"column {name} must hold numbers") from None


def _parquet_columns(path: Path, source, where: str) -> dict[str, np.ndarray]:
    import pyarrow.parquet as pq   # only for a Parquet trace

    try:
        table = pq.read_table(path)
    except Exception as exc:  # noqa: BLE001 (pyarrow raises several kinds for a corrupt file)
        raise ConfigError(source, f"{where}.file", str(path),
                          f"a readable Parquet file ({type(exc).__name__}: {cut(str(exc))})") from None
    cols = set(table.column_names)
    if not {"t", "driver.steering_wheel_angle"} <= cols:
        raise ConfigError(source, f"{where}.file", str(path),
                          "a Parquet trace needs columns t and driver.steering_wheel_angle")
    out = {"t": "t", "swa": "driver.steering_wheel_angle", "torque": "driver.torque",
           "brake": "driver.brake_pressure"}
    return {key: _numbers(table.column(col).to_numpy(zero_copy_only=False), source, where, path, col)
            for key, col in out.items() if col in cols}


def _csv_columns(path: Path, source, where: str) -> dict[str, np.ndarray]:
    try:
        data = np.genfromtxt(path, delimiter=",", names=True, dtype=float, encoding="utf-8")
    except (ValueError, OSError) as exc:   # UnicodeDecodeError is a ValueError
        raise ConfigError(source, f"{where}.file", str(path), f"unreadable CSV: {cut(str(exc))}") from None
    names = data.dtype.names or ()
    if "t" not in names or "steering_wheel_angle_deg" not in names:
        raise ConfigError(source, f"{where}.file", str(path),
                          "a CSV trace needs a header with columns t, steering_wheel_angle_deg "
                          "(optional: torque [N m], brake_pressure [bar])")
    data = np.atleast_1d(data)
    out = {"t": np.asarray(data["t"], float),
           "swa": np.radians(np.asarray(data["steering_wheel_angle_deg"], float))}
    for key, col in (("torque", "torque"), ("brake", "brake_pressure")):
        if col in names:
            out[key] = np.asarray(data[col], float)
    return out


def _load_trace(path: Path, source, where: str) -> dict[str, np.ndarray]:
    """Trace columns in SI (t [s], swa [rad], torque [N m], brake [bar])."""
    if not is_file(path):
        raise ConfigError(source, f"{where}.file", str(path), "trace file not found")
    read = _parquet_columns if path.suffix.lower() == ".parquet" else _csv_columns
    out = read(path, source, where)
    ok = np.isfinite(out["t"]) & np.isfinite(out["swa"])
    out = {k: v[ok] for k, v in out.items()}
    if out["t"].size < 2 or np.any(np.diff(out["t"]) <= 0):
        raise ConfigError(source, f"{where}.file", str(path),
                          "the trace needs at least 2 rows with strictly increasing t")
    return out


class ReplayDriver:
    """Steering-wheel angle (and optionally torque and brake) replayed from a recorded trace,
    linearly interpolated, held at the first and last values outside the trace; PI speed hold.

    A relative ``file`` is taken relative to the scenario file, then to the working directory.
    """

    Options = ReplayOptions

    def __init__(self, options: ReplayOptions, trace: dict[str, np.ndarray], source=None,
                 where: str = "driver.options"):
        self.options = options
        self.rate_hz = options.rate_hz
        self._hold = SpeedHold(options)
        self._trace = trace
        for key, flag in (("torque", options.replay_torque), ("brake", options.replay_brake)):
            if flag and key not in trace:
                raise ConfigError(source, f"{where}.replay_{key}", True,
                                  f"the trace {options.file} has no {key} column")

    @classmethod
    def from_options(cls, options: dict, source=None, where="driver.options") -> "ReplayDriver":
        o = from_mapping(ReplayOptions, options, source, where)
        return cls(o, _load_trace(o.trace_path(source), source, where), source, where)

    def reset(self, ctx: PluginContext) -> None:
        self._hold.reset(ctx)

    def _at(self, key: str, t: float) -> float:
        tr = self._trace
        return float(np.interp(t - self.options.time_offset, tr["t"], tr[key]))

    def update(self, t: float, sensors: SensorFrame) -> DriverDemand:
        o = self.options
        torque = self._hold.torque(t, sensors)
        if o.replay_torque:
            torque += self._at("torque", t)
        brake = max(self._at("brake", t), 0.0) if o.replay_brake else 0.0
        return DriverDemand(steering_wheel_angle=o.scale * self._at("swa", t), torque=torque,
                            brake_pressure=brake)
