"""The sensor suite: what the ECU measures, with noise, bias, rate, latency and quantisation.

Each sensor group samples recorded truth channels (so it reads no MjData): at its own rate it
takes the truth ``latency`` seconds old, adds a constant bias and white Gaussian noise from
the suite's seeded generator, quantises, and holds the value until its next sample.

Groups: ``imu`` (specific force and angular rate at the IMU mount, IMU frame), ``wheel_speed``
(optional encoder: counts per revolution over the sample period set the quantum),
``steer`` (road-wheel angles), ``motor_torque``, ``brake_pressure``, and optional ``gnss``
(position, velocity, heading; 10 Hz by default). The ``ideal`` preset has no noise, bias,
latency or quantisation and samples every group at 1 kHz. ``production`` is a production
car's CAN view (100 Hz); ``production_drive`` is the same with the wheel speed and torque an
in-wheel drive reports to a traction ECU: 1 kHz, 1 ms latency, the rotor position sensor's
16384 counts per revolution (a 14-bit resolver), whose counting over 1 ms quantises the wheel
speed to 0.38 rad/s (the quantisation slip estimators and controllers must live with).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehsim.jitcache import numba  # numba, with the kernel cache keyed to this source
from vehsim import channels as ch
from vehsim.config import from_mapping, param
from vehsim.ecu_api import SENSOR_GROUPS, GnssFix, SensorFrame


@dataclass(frozen=True, kw_only=True)
class SensorSpec:
    rate_hz: float = param(1000.0, unit="Hz", lo=0.1, hi=10000.0)
    noise: float = param(0.0, lo=0.0, doc="white-noise standard deviation, in the signal's unit")
    bias: float = param(0.0, doc="constant offset, in the signal's unit")
    latency: float = param(0.0, unit="s", lo=0.0, hi=1.0)
    resolution: float = param(0.0, lo=0.0, doc="quantum in the signal's unit; 0 = none")


@dataclass(frozen=True, kw_only=True)
class EncoderSpec(SensorSpec):
    counts_per_rev: int = param(0, lo=0, hi=100000, doc="encoder counts per revolution; 0 = ideal")


@dataclass(frozen=True, kw_only=True)
class GnssSpec:
    enabled: bool = param(False)
    rate_hz: float = param(10.0, unit="Hz", lo=0.1, hi=100.0)
    position_noise: float = param(0.0, unit="m", lo=0.0)
    velocity_noise: float = param(0.0, unit="m/s", lo=0.0)
    heading_noise: float = param(0.0, unit="rad", lo=0.0)
    latency: float = param(0.0, unit="s", lo=0.0, hi=1.0)


@dataclass(frozen=True, kw_only=True)
class SensorSuiteSpec:
    preset: str = param("ideal", choices=("ideal", "production", "production_drive"))
    imu_position: tuple[float, float, float] = param((0.0, 0.0, 0.0), unit="m",
                                                     doc="IMU mount in the chassis frame from the CG")
    accel: SensorSpec = SensorSpec()
    gyro: SensorSpec = SensorSpec()
    wheel_speed: EncoderSpec = EncoderSpec()
    steer: SensorSpec = SensorSpec()
    motor_torque: SensorSpec = SensorSpec()
    brake_pressure: SensorSpec = SensorSpec()
    gnss: GnssSpec = GnssSpec()


# A production-grade automotive sensor set: a MEMS IMU, ABS wheel-speed sensors timed by edge
# periods (about 0.1 % noise, so no counting quantisation), CAN rates and latencies.
PRODUCTION = {
    "accel": {"rate_hz": 100.0, "noise": 0.05, "bias": 0.02, "latency": 0.002},
    "gyro": {"rate_hz": 100.0, "noise": 0.002, "bias": 0.001, "latency": 0.002},
    "wheel_speed": {"rate_hz": 100.0, "noise": 0.05, "latency": 0.005},
    "steer": {"rate_hz": 100.0, "noise": 0.0005, "resolution": 0.0005, "latency": 0.005},
    "motor_torque": {"rate_hz": 100.0, "noise": 2.0, "latency": 0.005},
    "brake_pressure": {"rate_hz": 100.0, "noise": 0.2, "latency": 0.005},
    "gnss": {"position_noise": 0.02, "velocity_noise": 0.05, "heading_noise": 0.005, "latency": 0.05},
}


# The in-wheel drives' own signals to a traction ECU (module notes); the rest as PRODUCTION.
PRODUCTION_DRIVE = PRODUCTION | {
    "wheel_speed": {"rate_hz": 1000.0, "noise": 0.05, "latency": 0.001, "counts_per_rev": 16384},
    "motor_torque": {"rate_hz": 1000.0, "noise": 2.0, "latency": 0.001},
}
PRESETS = {"production": PRODUCTION, "production_drive": PRODUCTION_DRIVE}


def load_sensor_spec(cfg: dict, source=None, where: str = "sensors") -> SensorSuiteSpec:
    """Build the suite spec; a ``production`` or ``production_drive`` preset fills what the
    table does not set."""
    name = cfg.get("preset", "ideal")
    preset = PRESETS.get(name) if isinstance(name, str) else None   # anything else: from_mapping says why
    if preset is not None:
        merged = {k: dict(v) for k, v in preset.items()}
        for k, v in cfg.items():
            merged[k] = {**merged.get(k, {}), **v} if isinstance(v, dict) and k in merged else v
        cfg = merged
    return from_mapping(SensorSuiteSpec, cfg, source, where)


def sensor_channel_names(spec: SensorSuiteSpec) -> list[str]:
    """The names of this suite's channels, in order (recorded as ``sensor.<name>``)."""
    w = ch.WHEEL_SUFFIXES
    names = ["ax", "ay", "az", "roll_rate", "pitch_rate", "yaw_rate"]
    names += [f"wheel_speed_{s}" for s in w] + [f"wheel_accel_{s}" for s in w]
    names += [f"steer_{s}" for s in w] + ["steering_wheel_angle"]
    names += [f"motor_torque_{s}" for s in w] + [f"brake_pressure_{s}" for s in w]
    if spec.gnss.enabled:
        names += ["gnss_x", "gnss_y", "gnss_vx", "gnss_vy", "gnss_heading"]
    return names


# Groups in the order of the channel vector; each samples its truth columns on its own grid.
_GROUPS = SENSOR_GROUPS
_NOISE_BLOCK = 1 << 14  # standard normals drawn per refill of the noise buffer
_ABSENT = 1 << 62       # the sample period [steps] of a group the suite does not have
_new_frame = object.__new__


@numba.njit(cache=True)
def _sample(k, rec, base, steering_wheel_angle, dt, col, pos, grp, bias, noise, quantum, g_every,
            g_lag, g_state, wheel_pos, accel_pos, swa_pos, gnss_pos, values, normals, n_used, fresh,
            stamp):
    """Sample every group whose sample instant has passed at step ``k`` into ``values``
    (``rec[j]`` holds the truth of step base + j).

    g_state[g] = [next sample step, last sample instant, previous sample instant]; ``fresh[g]``
    is set when group g samples in this call, ``stamp[g]`` to the time [s] of the truth row it
    read. Returns the number of normals used and whether the GNSS group sampled.
    """
    gnss_sampled = False
    n_groups = g_every.shape[0]
    for g in range(n_groups):
        fresh[g] = False
        st = g_state[g]
        if k < st[0]:
            continue
        instant = k - k % g_every[g]  # the latest sample instant at or before k
        st[0] = instant + g_every[g]
        st[2] = st[1]
        st[1] = instant
        r = max(instant - g_lag[g], 0)
        fresh[g] = True
        stamp[g] = r * dt
        for c in range(col.shape[0]):
            if grp[c] != g:
                continue
            v = rec[r - base, col[c]] + bias[c]
            if noise[c] > 0.0:
                v += noise[c] * normals[n_used]
                n_used += 1
            if quantum[c] > 0.0:
                v = np.round(v / quantum[c]) * quantum[c]
            if g == 2 and st[2] >= 0:  # wheel speed: acceleration over the time between samples
                values[accel_pos + pos[c] - wheel_pos] = (v - values[pos[c]]) / ((st[1] - st[2]) * dt)
            values[pos[c]] = v
        if g == 6:
            gnss_sampled = True
            # The receiver reports world-frame velocity: rotate the body-frame truth by yaw.
            vx, vy, yaw = values[gnss_pos + 2], values[gnss_pos + 3], values[gnss_pos + 4]
            values[gnss_pos + 2] = math.cos(yaw) * vx - math.sin(yaw) * vy
            values[gnss_pos + 3] = math.sin(yaw) * vx + math.cos(yaw) * vy
    values[swa_pos] = steering_wheel_angle
    return n_used, gnss_sampled


class SensorSuite:
    """Samples the recorded truth into :class:`SensorFrame` objects for the ECU.

    All groups are sampled by one compiled kernel into the ``sensor.*`` channel vector; each
    frame gets its own copy of that vector (frames a plug-in keeps never change).
    """

    def __init__(self, spec: SensorSuiteSpec, dt: float, seed: int):
        self.spec = spec
        self.dt = dt
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5E05]))
        self.names = sensor_channel_names(spec)
        ti, at = ch.TRUTH_INDEX, {n: i for i, n in enumerate(self.names)}
        wheels = ch.WHEEL_SUFFIXES
        ws = spec.wheel_speed
        encoder_quantum = 0.0
        if ws.counts_per_rev > 0:
            # Counting edges over one sample period: one count is 2 pi / (N T) rad/s.
            encoder_quantum = 2.0 * math.pi / (ws.counts_per_rev * (1.0 / ws.rate_hz))
        g = spec.gnss
        gnss_spec = SensorSpec(rate_hz=g.rate_hz, latency=g.latency)
        # group -> (spec, [(truth column, channel name, noise)]) ; quantum per group
        layout = {
            "accel": (spec.accel, [("imu_fx", "ax"), ("imu_fy", "ay"), ("imu_fz", "az")]),
            "gyro": (spec.gyro, [("imu_wx", "roll_rate"), ("imu_wy", "pitch_rate"), ("imu_wz", "yaw_rate")]),
            "wheel_speed": (ws, [(f"omega_{w}", f"wheel_speed_{w}") for w in wheels]),
            "steer": (spec.steer, [(f"steer_{w}", f"steer_{w}") for w in wheels]),
            "motor_torque": (spec.motor_torque, [(f"torque_motor_{w}", f"motor_torque_{w}") for w in wheels]),
            "brake_pressure": (spec.brake_pressure, [(f"brake_pressure_{w}", f"brake_pressure_{w}") for w in wheels]),
        }
        if g.enabled:
            layout["gnss"] = (gnss_spec, [("x", "gnss_x"), ("y", "gnss_y"), ("vx", "gnss_vx"),
                                          ("vy", "gnss_vy"), ("yaw", "gnss_heading")])
        # Each channel has the unit of the truth it measures (the channel contract, vehsim.channels).
        self.units = {f"sensor.{channel}": ch.UNITS[truth] for _, comps in layout.values()
                      for truth, channel in comps}
        self.units |= {f"sensor.wheel_accel_{w}": "rad/s^2" for w in wheels}
        self.units["sensor.steering_wheel_angle"] = "rad"
        col, pos, grp, bias, noise, quantum, every, lag = [], [], [], [], [], [], [], []
        for gi, name in enumerate(_GROUPS):
            if name not in layout:
                every.append(_ABSENT)
                lag.append(0)
                continue
            gspec, comps = layout[name]
            every.append(max(int(round(1.0 / (gspec.rate_hz * dt))), 1))
            lag.append(int(round(gspec.latency / dt)))
            for j, (truth, channel) in enumerate(comps):
                col.append(ti[truth])
                pos.append(at[channel])
                grp.append(gi)
                if name == "gnss":
                    bias.append(0.0)
                    noise.append((g.position_noise, g.position_noise, g.velocity_noise,
                                  g.velocity_noise, g.heading_noise)[j])
                    quantum.append(0.0)
                else:
                    bias.append(gspec.bias)
                    noise.append(gspec.noise)
                    quantum.append(encoder_quantum if name == "wheel_speed" and encoder_quantum > 0
                                   else gspec.resolution)
        self._col, self._pos, self._grp = (np.array(a, dtype=np.int64) for a in (col, pos, grp))
        self._bias, self._noise, self._quantum = (np.array(a, dtype=float) for a in (bias, noise, quantum))
        self._every, self._lag = np.array(every, dtype=np.int64), np.array(lag, dtype=np.int64)
        self._state = np.zeros((len(_GROUPS), 3), dtype=np.int64)
        self._state[:, 1:] = -1  # no sample yet
        self._state[self._every == _ABSENT, 0] = _ABSENT  # absent groups are never due
        self._slots = (at["wheel_speed_fl"], at["wheel_accel_fl"], at["steering_wheel_angle"],
                       at.get("gnss_x", 0))
        # One buffer for the channel values and the groups' sample times: a frame takes one copy.
        n = len(self.names)
        self._buffer = np.zeros(n + len(_GROUPS))
        self._values, self._stamp = self._buffer[:n], self._buffer[n:]
        self._stamp[:] = np.nan
        self._fresh = np.zeros(len(_GROUPS), dtype=np.bool_)
        self._normals = np.empty(0)
        self._n_used = 0
        self._fix: GnssFix | None = None
        # the kernel's arguments that stay the same array objects for the whole run
        self._kernel_args = (dt, self._col, self._pos, self._grp, self._bias, self._noise, self._quantum,
                             self._every, self._lag, self._state, *self._slots, self._values)

    @property
    def lookback(self) -> int:
        """How many truth rows before the current step a sample may read (sample instants
        and lags) [steps]: a run recorded in chunks keeps them."""
        present = self._every != _ABSENT
        return int(np.max(self._lag[present] + self._every[present])) if present.any() else 1

    def sample(self, k: int, rec: np.ndarray, steering_wheel_angle: float, base: int = 0) -> SensorFrame:
        """The frame at step ``k`` (time k dt); ``rec`` holds the truth rows up to k, row j
        that of step base + j."""
        if self._n_used + self._col.size > self._normals.size:
            self._normals = self.rng.standard_normal(_NOISE_BLOCK)
            self._n_used = 0
        self._n_used, gnss_sampled = _sample(k, rec, base, steering_wheel_angle, *self._kernel_args,
                                             self._normals, self._n_used, self._fresh, self._stamp)
        buf = self._buffer.copy()
        buf.flags.writeable = False          # a frame is what was measured: no plug-in changes it
        fresh = self._fresh.copy()
        fresh.flags.writeable = False
        n, wheel, accel, swa, gnss = self._values.size, *self._slots
        v = buf[:n]
        if gnss_sampled:
            instant = int(self._state[6, 1])
            self._fix = GnssFix(x=v[gnss], y=v[gnss + 1], vx=v[gnss + 2], vy=v[gnss + 3],
                                heading=v[gnss + 4], time=max(instant - int(self._lag[6]), 0) * self.dt)
        # The hot path of every ECU tick: the frozen frame is filled without its __init__ (which
        # sets each of its 13 fields through object.__setattr__, twice the cost).
        frame = _new_frame(SensorFrame)
        frame.__dict__.update(t=k * self.dt, accel=v[0:3], gyro=v[3:6], wheel_speed=v[wheel:wheel + 4],
                              wheel_accel=v[accel:accel + 4], steer=v[accel + 4:accel + 8],
                              steering_wheel_angle=steering_wheel_angle, motor_torque=v[swa + 1:swa + 5],
                              brake_pressure=v[swa + 5:swa + 9], gnss=self._fix, fresh=fresh,
                              stamp=buf[n:], _values=v)
        return frame

    def values(self, frame: SensorFrame) -> np.ndarray:
        """The frame as the ``sensor.*`` channel values, in ``self.names`` order."""
        return frame._values
