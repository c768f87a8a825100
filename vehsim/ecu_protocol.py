"""The wire format between the simulator and an ECU served in another process (UDP, loopback).

Every datagram is a 24-byte header and a payload; all fields little-endian (``<``), floats
IEEE 754 float64, so sensor values and commands cross the link bit-exact.

Header (24 bytes, ``<4sHBBIqI``)::

    offset size type     field
    0      4    bytes    magic   b"VSEC"
    4      2    uint16   version PROTOCOL_VERSION (a mismatch is an error naming both)
    6      1    uint8    type    message type (below)
    7      1    uint8    flags   per type (below)
    8      4    uint32   seq     request number; a reply echoes its request's
    12     8    int64    step    physics step of the frame (FRAME, COMMAND, DROP), else 0
    20     4    uint32   length  payload bytes that follow (a datagram of another size is truncated)

Messages (S: simulator, E: ECU server)::

    type          dir  payload
    1 HELLO       S->E JSON (UTF-8): protocol, session (nonce), identity (hash) and its parts
                       (stack, driver, calibration, seed, dt, duration), dt, rows, n_steps, mode
    2 HELLO_ACK   E->S chunk 0 of the INFO blob (as CHUNK): JSON tick_every, units, logs
                       ([prefix, [names]] of every SignalLog the ECU records), pid
    3 FRAME       S->E 41 float64 + uint8 (329 bytes): t; accel[3] gyro[3] wheel_speed[4]
                       wheel_accel[4] steer[4] steering_wheel_angle motor_torque[4]
                       brake_pressure[4] stamp[7] gnss[6] (x y vx vy heading time; NaN
                       without a fix); fresh bitmask (bit g: SENSOR_GROUPS[g]).
                       flags bit 0: a GNSS fix is present
    4 COMMAND     E->S 14 float64 (112 bytes): DriverDemand (steering_wheel_angle, torque,
                       brake_pressure); ActuatorCommand (torque[4], brake_pressure[4],
                       steer_front, steer_rear; NaN when none); ECU compute time [us].
                       flags bit 0: the last layer ran (the ActuatorCommand is valid)
    5 ERROR       E->S uint8 code (1 plug-in error: the run fails with the text as its
                       cause; 2 link / session / identity) + UTF-8 text
    6 FETCH       S->E uint8 what (1 INFO, 2 LOG, 3 TIMING), 3 pad, uint32 chunk index,
                       int64 start, int64 stop (24 bytes): a chunk of a blob
    7 CHUNK       E->S uint8 what, 3 pad, uint32 index, uint32 count, then <= CHUNK_BYTES
                       of the blob. LOG blob (steps start..stop-1): per SignalLog in INFO
                       order, uint32 n, int64 steps[n], float64 rows[n, len(names)]; TIMING:
                       JSON of EcuStack.timing()
    8 DROP        S->E (step in the header): the ECU forgets rows before it (drop_before)
    9 ACK         E->S empty: DROP or BYE done
    10 BYE        S->E empty: the session ends (``--once``: the server exits)

Lock-step: the simulator sends a request and waits for the reply with its seq, resending the
same datagram every ``resend_interval``; the server answers a repeated seq from its cache
without running anything again. :func:`unpack` validates magic, version, type and lengths
and raises :class:`LinkError` naming what is wrong.
"""

from __future__ import annotations

import hashlib
import json
import math
import struct
from dataclasses import dataclass

import numpy as np

from vehsim.ecu_api import SENSOR_GROUPS, ActuatorCommand, DriverDemand, GnssFix, SensorFrame

PROTOCOL_VERSION = 1
MAGIC = b"VSEC"
HEADER = struct.Struct("<4sHBBIqI")
CHUNK_BYTES = 60_000          # of a blob per datagram (loopback takes 65,507)
MAX_DATAGRAM = 65_535

HELLO, HELLO_ACK, FRAME, COMMAND, ERROR, FETCH, CHUNK, DROP, ACK, BYE = range(1, 11)
NAMES = {HELLO: "HELLO", HELLO_ACK: "HELLO_ACK", FRAME: "FRAME", COMMAND: "COMMAND", ERROR: "ERROR",
         FETCH: "FETCH", CHUNK: "CHUNK", DROP: "DROP", ACK: "ACK", BYE: "BYE"}
INFO, LOG, TIMING = 1, 2, 3           # FETCH / CHUNK: which blob
E_PLUGIN, E_LINK = 1, 2               # ERROR codes
F_GNSS = F_HAS_COMMAND = 1            # flags bit 0 of FRAME / COMMAND

N_FRAME = 41                          # float64 of a FRAME
FRAME_BYTES = N_FRAME * 8 + 1
COMMAND_BYTES = 14 * 8
FETCH_FMT = struct.Struct("<BxxxIqq")
CHUNK_HEAD = struct.Struct("<BxxxII")
# fixed payload sizes; None: any (at least ``_MIN``)
_SIZE = {FRAME: FRAME_BYTES, COMMAND: COMMAND_BYTES, FETCH: FETCH_FMT.size, DROP: 0, ACK: 0, BYE: 0}
_MIN = {CHUNK: CHUNK_HEAD.size, HELLO_ACK: CHUNK_HEAD.size, ERROR: 1, HELLO: 2}
_GNSS = slice(35, 41)


class LinkError(RuntimeError):
    """A bad message, a silent or vanished ECU, a mismatched scenario: the link failed."""


@dataclass(frozen=True)
class Message:
    type: int
    seq: int
    step: int = 0
    flags: int = 0
    payload: bytes = b""

    @property
    def name(self) -> str:
        return NAMES.get(self.type, str(self.type))


def pack(msg: Message) -> bytes:
    return HEADER.pack(MAGIC, PROTOCOL_VERSION, msg.type, msg.flags, msg.seq & 0xFFFFFFFF,
                       msg.step, len(msg.payload)) + msg.payload


def peek_type(data: bytes) -> int | None:
    """The message type of a datagram whose header looks right (magic, version), else None:
    a look without unpacking the payload."""
    if len(data) < HEADER.size:
        return None
    magic, version, kind = HEADER.unpack_from(data)[:3]
    return kind if magic == MAGIC and version == PROTOCOL_VERSION else None


def unpack(data: bytes) -> Message:
    """The message in datagram ``data``; LinkError for anything that is not a whole, valid
    message of this protocol version."""
    if len(data) < HEADER.size:
        raise LinkError(f"truncated message: {len(data)} bytes, the header alone is {HEADER.size}")
    magic, version, kind, flags, seq, step, length = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise LinkError(f"not a vehsim ECU-link message: magic {magic!r}, expected {MAGIC!r}")
    if version != PROTOCOL_VERSION:
        raise LinkError(f"protocol version mismatch: the message is version {version}, this side "
                        f"speaks version {PROTOCOL_VERSION} (run the same vehsim on both sides)")
    if kind not in NAMES:
        raise LinkError(f"unknown message type {kind} (known: 1..{len(NAMES)})")
    payload = data[HEADER.size:]
    if len(payload) != length:
        raise LinkError(f"truncated {NAMES[kind]}: header says {length} payload bytes, got {len(payload)}")
    want = _SIZE.get(kind)
    if (want is not None and length != want) or length < _MIN.get(kind, 0):
        need = want if want is not None else f"at least {_MIN[kind]}"
        raise LinkError(f"bad {NAMES[kind]}: {length} payload bytes, expected {need}")
    return Message(kind, seq, step, flags, payload)


# ---- FRAME ---------------------------------------------------------------------------------

def frame_payload(frame: SensorFrame) -> tuple[bytes, int]:
    """(payload, flags) of a sensor frame."""
    g = frame.gnss
    gnss = (math.nan,) * 6 if g is None else (g.x, g.y, g.vx, g.vy, g.heading, g.time)
    values = np.concatenate(([frame.t], frame.accel, frame.gyro, frame.wheel_speed, frame.wheel_accel,
                             frame.steer, [frame.steering_wheel_angle], frame.motor_torque,
                             frame.brake_pressure, frame.stamp, gnss)).astype("<f8", copy=False)
    if values.size != N_FRAME:
        raise LinkError(f"a sensor frame of {values.size} values, the protocol carries {N_FRAME}")
    mask = sum(1 << i for i, f in enumerate(frame.fresh) if f)
    return values.tobytes() + bytes([mask]), F_GNSS if g is not None else 0


def read_frame(msg: Message) -> SensorFrame:
    """The sensor frame of a FRAME: one read-only buffer its arrays view (as the sensor
    suite's frames); the GNSS position, velocity and heading numpy floats as there."""
    buf = np.frombuffer(msg.payload, "<f8", count=N_FRAME).astype(float)
    buf.flags.writeable = False
    mask = msg.payload[-1]
    fresh = np.array([(mask >> i) & 1 for i in range(len(SENSOR_GROUPS))], dtype=bool)
    fresh.flags.writeable = False
    gnss = None
    if msg.flags & F_GNSS:
        x, y, vx, vy, heading, t = buf[_GNSS]
        gnss = GnssFix(x=x, y=y, vx=vx, vy=vy, heading=heading, time=float(t))
    return SensorFrame(t=float(buf[0]), accel=buf[1:4], gyro=buf[4:7], wheel_speed=buf[7:11],
                       wheel_accel=buf[11:15], steer=buf[15:19], steering_wheel_angle=float(buf[19]),
                       motor_torque=buf[20:24], brake_pressure=buf[24:28], gnss=gnss, fresh=fresh,
                       stamp=buf[28:35])


# ---- COMMAND -------------------------------------------------------------------------------

def command_payload(demand: DriverDemand, command: ActuatorCommand | None, compute_us: float) -> tuple[bytes, int]:
    values = np.full(14, math.nan)
    demand.write(values[0:3])
    if command is not None:
        command.write(values[3:13])
    values[13] = compute_us
    return values.astype("<f8").tobytes(), F_HAS_COMMAND if command is not None else 0


def read_command(msg: Message) -> tuple[DriverDemand, ActuatorCommand | None, float]:
    """(demand, command or None, ECU compute time [us]) of a COMMAND."""
    v = np.frombuffer(msg.payload, "<f8").astype(float)
    demand = DriverDemand(float(v[0]), float(v[1]), float(v[2]))
    command = None
    if msg.flags & F_HAS_COMMAND:
        command = ActuatorCommand(torque=v[3:7].copy(), brake_pressure=v[7:11].copy(),
                                  steer_front=float(v[11]), steer_rear=float(v[12]))
    return demand, command, float(v[13])


# ---- ERROR, FETCH, CHUNK, blobs -----------------------------------------------------------

def error_payload(code: int, text: str) -> bytes:
    return bytes([code]) + text.encode("utf-8", "replace")


def read_error(msg: Message) -> tuple[int, str]:
    return msg.payload[0], msg.payload[1:].decode("utf-8", "replace")


def fetch_payload(what: int, index: int, start: int = 0, stop: int = 0) -> bytes:
    return FETCH_FMT.pack(what, index, start, stop)


def read_fetch(msg: Message) -> tuple[int, int, int, int]:
    """(what, chunk index, start, stop) of a FETCH."""
    return FETCH_FMT.unpack(msg.payload)


def chunk_payload(what: int, blob: bytes, index: int) -> bytes:
    """Chunk ``index`` of ``blob`` (LinkError past its end)."""
    count = max(math.ceil(len(blob) / CHUNK_BYTES), 1)
    if not 0 <= index < count:
        raise LinkError(f"chunk {index} asked of a blob of {count} chunks")
    return CHUNK_HEAD.pack(what, index, count) + blob[index * CHUNK_BYTES:(index + 1) * CHUNK_BYTES]


def read_chunk(msg: Message) -> tuple[int, int, int, bytes]:
    """(what, index, count, bytes) of a CHUNK or HELLO_ACK."""
    what, index, count = CHUNK_HEAD.unpack_from(msg.payload)
    if count < 1 or index >= count:
        raise LinkError(f"bad {msg.name}: chunk {index} of {count}")
    return what, index, count, msg.payload[CHUNK_HEAD.size:]


def json_blob(value) -> bytes:
    return json.dumps(value, allow_nan=True).encode()


def log_blob(logs, start: int, stop: int) -> bytes:
    """The raw rows every SignalLog in ``logs`` needs for the columns of steps start..stop-1."""
    parts = []
    for log in logs:
        lo, hi = log.span(start, stop)
        parts += [struct.pack("<I", hi - lo), log.steps[lo:hi].astype("<i8").tobytes(),
                  log.rows[lo:hi].astype("<f8").tobytes()]
    return b"".join(parts)


def read_log_blob(blob: bytes, layout) -> list[tuple[np.ndarray, np.ndarray]]:
    """(steps, rows) per SignalLog of ``layout`` ([prefix, names] each) from a LOG blob."""
    out, at = [], 0
    try:
        for _, names in layout:
            (n,) = struct.unpack_from("<I", blob, at)
            at += 4
            steps = np.frombuffer(blob, "<i8", count=n, offset=at).astype(np.int64)
            at += 8 * n
            rows = np.frombuffer(blob, "<f8", count=n * len(names), offset=at).astype(float)
            at += 8 * n * len(names)
            out.append((steps, rows.reshape(n, len(names))))
    except (struct.error, ValueError) as exc:
        raise LinkError(f"bad LOG blob ({len(blob)} bytes): {exc}") from None
    if at != len(blob):
        raise LinkError(f"bad LOG blob: {len(blob) - at} bytes left over")
    return out


# ---- the scenario identity both sides compare at HELLO ---------------------------------------

def _digest(value) -> str:
    text = json.dumps(value, sort_keys=True, default=repr, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def scenario_identity(scenario) -> dict[str, str]:
    """What makes two sides run the same ECU: its stack (stages, options, bindings), the
    driver, the ECU's calibration, seed, dt and duration; each part a short hash or value."""
    f = scenario.file
    stack = scenario.stack.describe()
    stack.pop("file", None)      # where the stages came from is no part of what they are
    # every field of the calibrations (a dataclass repr): one added later is compared too
    calibration = repr(scenario.calibration)
    driver = {"name": f.driver.name, "options": f.driver.options,
              "calibration": repr(scenario.driver_calibration), "track": repr(f.track)}
    return {"stack": _digest(stack), "driver": _digest(driver), "calibration": _digest(calibration),
            "seed": str(f.seed), "dt": repr(f.plant.dt), "duration": repr(f.duration)}


def identity_hash(parts: dict[str, str]) -> str:
    return _digest(parts)


def identity_difference(ours: dict[str, str], theirs: dict[str, str]) -> str:
    """What differs between two identities ('' when nothing), for the ERROR text."""
    keys = sorted(set(ours) | set(theirs))
    diff = [f"{k} (sim {theirs.get(k)!s}, ECU {ours.get(k)!s})" for k in keys if ours.get(k) != theirs.get(k)]
    return ", ".join(diff)
