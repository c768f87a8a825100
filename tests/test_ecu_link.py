"""The ECU over UDP (controller in the loop) and the command-link model.

References: the in-process run (:class:`vehsim.ecu_loop.EcuStack` in the simulator's own
process) is the reference of every UDP run: lock-step over UDP must give the same channels
bit for bit (tolerance zero; wall-clock ``ecu.*`` channels excepted), with and without a
latency / jitter / loss model. The link model's reference is arithmetic: a command delayed
by d [s] is applied ceil(d / dt) physics steps later.
"""

from __future__ import annotations

import json
import math
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim import ecu_protocol as p
from vehsim.ecu_api import SENSOR_GROUPS, ActuatorCommand, DriverDemand, GnssFix, SensorFrame
from vehsim.ecu_remote import RemoteOptions
from vehsim.errors import ConfigError
from vehsim.link_model import CommandLink, LinkSpec

SPEED = SCENARIOS / "speed_estimation_braking.toml"     # an estimator stack of four, 100 Hz
COAST = SCENARIOS / "straight_coast.toml"


def _coast(duration=1.0, **overrides):
    return vehsim.load_scenario(COAST, duration=duration, speed_kph=50.0, **{"output.rrd": False, **overrides})


def _same_channels(a, b) -> None:
    """Every channel of run ``a`` is in run ``b`` with the same bits, wall-clock ecu.* aside;
    ``b`` may have link.* besides (recorded over UDP even without a link model)."""
    names = [k for k in a.channels if not k.startswith("ecu.")]
    extra = {k for k in b.channels if not k.startswith("ecu.")} - set(names)
    assert names and all(k.startswith("link.") for k in extra), extra
    assert set(names) <= set(b.channels)
    differ = [k for k in names if a[k].tobytes() != b[k].tobytes()]
    assert not differ, differ


# ---- protocol -------------------------------------------------------------------------------

def _random_frame(rng, gnss: bool) -> SensorFrame:
    v = rng.standard_normal(35) * 10.0 ** rng.integers(-300, 300, 35)   # far apart exponents
    v[28] = math.nan                                                    # a stamp before any sample
    buf = v.copy()
    buf.flags.writeable = False
    fix = GnssFix(*(np.float64(x) for x in rng.standard_normal(5)), time=float(rng.random())) if gnss else None
    fresh = rng.random(len(SENSOR_GROUPS)) < 0.5
    return SensorFrame(t=float(buf[0]), accel=buf[1:4], gyro=buf[4:7], wheel_speed=buf[7:11],
                       wheel_accel=buf[11:15], steer=buf[15:19], steering_wheel_angle=float(buf[19]),
                       motor_torque=buf[20:24], brake_pressure=buf[24:28], gnss=fix, fresh=fresh,
                       stamp=buf[28:35])


@pytest.mark.parametrize("gnss", [False, True])
def test_a_frame_crosses_the_wire_bit_exact(gnss):
    rng = np.random.default_rng(14)
    fields = ("accel", "gyro", "wheel_speed", "wheel_accel", "steer", "motor_torque", "brake_pressure", "stamp")
    for _ in range(50):
        frame = _random_frame(rng, gnss)
        payload, flags = p.frame_payload(frame)
        got = p.read_frame(p.unpack(p.pack(p.Message(p.FRAME, 7, 123, flags, payload))))
        # bit-exact: tobytes compares NaN and -0.0 too, which == would not
        for name in fields:
            assert getattr(got, name).tobytes() == getattr(frame, name).tobytes(), name
        assert np.float64(got.t).tobytes() == np.float64(frame.t).tobytes()
        assert got.steering_wheel_angle == frame.steering_wheel_angle
        assert np.array_equal(got.fresh, frame.fresh) and not got.fresh.flags.writeable
        assert (got.gnss is None) == (not gnss)
        if gnss:
            # the plug-ins see numpy floats for position/velocity/heading, as in-process
            assert got.gnss == frame.gnss and type(got.gnss.x) is np.float64


def test_a_command_crosses_the_wire_bit_exact():
    demand = DriverDemand(0.1234567890123, -250.0, 3.5)
    command = ActuatorCommand(torque=np.array([1e-300, -0.0, 5.0, math.pi]),
                              brake_pressure=np.array([0.0, 1.0, 2.0, 3.0]), steer_front=0.01, steer_rear=-0.02)
    for cmd in (command, None):
        payload, flags = p.command_payload(demand, cmd, 12.5)
        d, c, us = p.read_command(p.unpack(p.pack(p.Message(p.COMMAND, 1, 10, flags, payload))))
        assert d == demand and us == 12.5
        if cmd is None:
            assert c is None       # the last layer did not run: no command to apply
        else:
            assert c.torque.tobytes() == command.torque.tobytes()
            assert c.brake_pressure.tobytes() == command.brake_pressure.tobytes()
            assert (c.steer_front, c.steer_rear) == (0.01, -0.02)


def _datagram(kind=p.FRAME, payload=b"x" * p.FRAME_BYTES, version=p.PROTOCOL_VERSION, magic=p.MAGIC):
    return p.HEADER.pack(magic, version, kind, 0, 1, 0, len(payload)) + payload


@pytest.mark.parametrize("data, words", [
    (b"VSEC\x01", ["truncated message", "5 bytes", "24"]),
    (_datagram()[:-3], ["truncated FRAME", "326"]),
    (_datagram(magic=b"HTTP"), ["magic", "HTTP"]),
    (_datagram(version=9), ["version 9", f"version {p.PROTOCOL_VERSION}"]),
    (_datagram(kind=42), ["unknown message type 42"]),
    (_datagram(kind=p.COMMAND, payload=b"\0" * 8), ["bad COMMAND", "8 payload bytes", "112"]),
])
def test_a_bad_message_is_a_clear_link_error(data, words):
    # each check names what is wrong, so a mismatched peer is found without a packet capture
    with pytest.raises(p.LinkError) as exc:
        p.unpack(data)
    assert all(w in str(exc.value) for w in words), str(exc.value)


def test_a_log_blob_rebuilds_the_same_columns():
    from vehsim.signal_log import SignalLog

    log = SignalLog("est.x", ("a", "b"), 10)
    for k in (0, 10, 20, 30):
        log.add(k, np.array([k * 0.1, -k]))
    layout = [[log.prefix, list(log.names)]]
    for start, stop, n_rows in ((0, 40, 4), (15, 25, 2), (31, 35, 1), (5, 6, 1)):
        (steps, rows), = p.read_log_blob(p.log_blob([log], start, stop), layout)
        copy = SignalLog(log.prefix, log.names, len(steps))
        for s, r in zip(steps, rows):
            copy.add(int(s), r)
        want, got = log.columns(start, stop), copy.columns(start, stop)
        assert want.keys() == got.keys() and all(want[k].tobytes() == got[k].tobytes() for k in want)
        assert len(steps) == n_rows     # the rows the range needs (the held one too), not the whole log


# ---- the link model -----------------------------------------------------------------------

def _link(dt=1e-3, tick=10, seed=0, **spec):
    applied = []
    link = CommandLink(LinkSpec(**spec), dt, seed, tick, 40000, applied.append, record=True)
    return link, applied


@pytest.mark.parametrize("latency_ms, steps", [(0.0, 0), (5.0, 5), (2.5, 3), (10.0, 10), (0.001, 1)])
def test_latency_delays_a_command_to_the_step_its_arrival_falls_on(latency_ms, steps):
    link, applied = _link(latency_ms=latency_ms)
    link.send(100, "cmd")
    if steps:
        # with step 100 done (k = 101), MuJoCo's loop must stop right after step 100 + steps
        assert link.steps_until_arrival(101, 10) == steps
    for k in range(100, 100 + steps):
        link.deliver(k)
        assert not applied, k       # not before its arrival
    link.deliver(100 + steps)
    assert applied == ["cmd"]


def test_seeded_loss_is_reproducible_and_near_its_probability():
    def lost(seed):
        link, _ = _link(loss=0.3, seed=seed)
        for k in range(0, 20000, 10):
            link.send(k, k)
        return link.sent_log.rows[:, 0].copy(), link.counts["lost"]

    a, n_a = lost(1)
    b, _ = lost(1)
    c, _ = lost(2)
    assert np.array_equal(a, b)        # same seed, same losses
    assert not np.array_equal(a, c)    # another seed, other losses
    # 2000 commands, p = 0.3: 600 +- 20.5 (1 sigma); 5 sigma
    assert abs(n_a - 600) < 5 * math.sqrt(2000 * 0.3 * 0.7)


@pytest.mark.parametrize("kind, most", [("uniform", 4.0), ("normal", 12.0)])
def test_jitter_is_bounded_and_commands_arrive_in_order(kind, most):
    link, applied = _link(latency_ms=1.0, jitter_ms=4.0, jitter=kind, tick=1)
    ages, arrival_order = [], []
    for k in range(0, 3000):
        link.send(k, k)
        link.deliver(k)
        ages += [k - a for a in applied]
        arrival_order += applied
        applied.clear()
    ages = np.array(ages)
    # delay = 1 ms + jitter in [0, most] ms -> ceil: 1 .. 1 + most steps
    assert ages.min() >= 1 and ages.max() <= 1 + most
    assert len(set(ages)) >= 4          # the jitter spreads the delay (a constant one would not)
    assert np.all(np.diff(arrival_order) > 0)       # never an older command after a newer one
    assert link.counts["overtaken"] > 0 and link.counts["overtaken"] + len(arrival_order) + \
        len(link._pending) == 3000
    delivered = link.sent_log.rows[:, 0]
    assert delivered.sum() == len(arrival_order) + len(link._pending)   # overtaken rows marked 0


def _torque_step(**link):
    s = _coast(**{"controller.name": "plugins_for_tests:NanTorque",
                  "controller.options": {"at": 0.5, "value": 50.0}, **({"ecu.link": link} if link else {})})
    res = vehsim.run(s)
    assert res.ok, res.failure
    return res


def test_latency_shifts_the_applied_command_by_whole_physics_steps():
    base = _torque_step()
    j0 = int(np.argmax(base["torque_cmd_fl"] > 0))
    assert j0 > 0 and "link.delivered" not in base.channels    # no model: nothing recorded
    for latency, shift in ((5.0, 5), (2.5, 3), (20.0, 20)):
        res = _torque_step(latency_ms=latency)
        # the actuator target rises exactly `shift` steps later, as ceil(latency / dt) says
        assert int(np.argmax(res["torque_cmd_fl"] > 0)) == j0 + shift, latency
        assert np.all(res["link.age_ms"][j0 + shift:] == pytest.approx(latency if latency != 2.5 else 3.0))


@pytest.mark.parametrize("field, value, words", [
    ("latency_ms", -1.0, ["ecu.link.latency_ms", "-1.0", "allowed [0, 1000] ms"]),
    ("jitter_ms", 5000.0, ["ecu.link.jitter_ms", "allowed [0, 1000] ms"]),
    ("loss", 1.5, ["ecu.link.loss", "1.5", "allowed [0, 1]"]),
    ("mode", "fast", ["ecu.link.mode", "lockstep, realtime"]),
    ("jitter", "pink", ["ecu.link.jitter", "uniform, normal"]),
    ("delay", 1.0, ["ecu.link.delay", "unknown key", "latency_ms"]),
])
def test_a_bad_link_table_is_a_load_error_naming_file_field_value_and_range(field, value, words):
    with pytest.raises(ConfigError) as exc:
        _coast(**{f"ecu.link.{field}": value})
    assert all(w in str(exc.value) for w in words) and "straight_coast.toml" in str(exc.value), str(exc.value)


@pytest.mark.parametrize("endpoint, words", [
    ("udp://10.0.0.1:5000", ["loopback only", "10.0.0.1"]),
    ("tcp://127.0.0.1:5", ["udp://127.0.0.1:PORT"]),
    ("udp://127.0.0.1:0", ["[1, 65535]"]),
])
def test_an_endpoint_off_the_loopback_is_refused(endpoint, words):
    with pytest.raises(ConfigError) as exc:
        vehsim.run(_coast(), ecu=endpoint)
    assert all(w in str(exc.value) for w in words), str(exc.value)


# ---- over UDP ------------------------------------------------------------------------------

def test_lockstep_udp_is_bit_identical_to_in_process():
    s = vehsim.load_scenario(SPEED, duration=1.0, **{"output.rrd": False})
    local, remote = vehsim.run(s), vehsim.run(s, ecu="udp")
    assert local.ok and remote.ok, remote.failure
    assert any(k.startswith("est.kalman.") for k in remote.channels)      # the ECU's channels came back
    assert any(k.endswith(".compute_us") for k in remote.channels)
    _same_channels(local, remote)
    link = remote.metrics["ecu_link"]
    assert link["transport"] == "udp" and link["replies"] == link["frames_sent"] == 100
    assert remote.ecu_timing.keys() == local.ecu_timing.keys()


def test_lockstep_udp_is_bit_identical_with_a_lossy_jittery_link():
    # 15 ms of jitter at a 10 ms tick: some commands are overtaken; 20 % lost
    link = {"latency_ms": 3.0, "jitter_ms": 15.0, "loss": 0.2, "seed": 5}
    s = vehsim.load_scenario(SPEED, duration=1.0, **{"output.rrd": False, "ecu.link": link})
    local, remote = vehsim.run(s), vehsim.run(s, ecu="udp")
    assert local.ok and remote.ok, remote.failure
    _same_channels(local, remote)
    a, b = local.metrics["ecu_link"], remote.metrics["ecu_link"]
    assert a["lost"] > 0 and a["overtaken"] > 0       # the model was exercised, not idle
    assert all(a[k] == b[k] for k in ("commands", "lost", "late", "overtaken", "applied"))
    assert np.isfinite(remote["link.age_ms"]).any() and "link.delivered" in local.channels


def test_a_server_that_never_answers_is_a_failed_run_within_the_timeout(tmp_path):
    silent = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    silent.bind(("127.0.0.1", 0))
    try:
        t0 = time.monotonic()
        res = vehsim.run(_coast(), tmp_path, ecu=f"udp://127.0.0.1:{silent.getsockname()[1]}",
                         ecu_options=RemoteOptions(hello_timeout=0.5))
        took = time.monotonic() - t0
    finally:
        silent.close()
    assert res.status == "failed" and res.failure["time"] == 0.0
    assert "no reply" in res.failure["cause"] and "HELLO" in res.failure["cause"], res.failure
    assert took < 5.0           # the timeout bounds it (plus loading), it does not hang
    assert json.loads((tmp_path / "metrics.json").read_text())["status"] == "failed"


def test_nothing_listening_is_a_failed_run_at_once():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()           # the port is closed: the kernel answers "port unreachable"
    res = vehsim.run(_coast(), ecu=f"udp://127.0.0.1:{port}", ecu_options=RemoteOptions(hello_timeout=30.0))
    assert res.status == "failed" and "connection refused" in res.failure["cause"], res.failure


def test_a_plugin_that_raises_in_the_server_fails_the_run_with_its_text(tmp_path):
    s = _coast(**{"controller.name": "plugins_for_tests:Raises"})
    local = vehsim.run(s)
    res = vehsim.run(s, tmp_path, ecu="udp")
    assert res.status == "failed" and "controller exploded on purpose" in res.failure["cause"]
    assert res.failure == local.failure        # the same time and the same cause as in-process
    _same_channels(local, res)                # the ECU's logs were fetched after the error
    t = pq.read_table(tmp_path / "timeseries.parquet")
    assert "cmd.torque_fl" in t.column_names and t.column("t").to_numpy()[-1] >= 0.3 - 0.002


CRASH = '''
import os, sys
from vehsim.ecu_api import ActuatorCommand, DriverDemand, RateOptions


class Crash:
    """Exits the whole process at t = 0.3 s, as a segfaulting extension would."""
    Options = RateOptions
    INPUTS = ()
    SIGNALS = ()
    ACCEPTS = (DriverDemand,)
    PRODUCES = ActuatorCommand

    def __init__(self, options=RateOptions()):
        self.rate_hz = options.rate_hz

    def reset(self, ctx):
        pass

    def update(self, t, sensors, inputs, upstream, demand):
        if t >= 0.3:
            sys.stderr.write("crashing on purpose\\n")
            sys.stderr.flush()
            os._exit(7)
        return ActuatorCommand(), {}
'''


def test_a_server_process_that_exits_fails_the_run_naming_its_exit_code(tmp_path, monkeypatch):
    (tmp_path / "crash_plugin.py").write_text(CRASH)
    monkeypatch.syspath_prepend(str(tmp_path))
    res = vehsim.run(_coast(**{"controller.name": "crash_plugin:Crash"}), tmp_path / "run", ecu="udp")
    cause = res.failure["cause"]
    assert res.status == "failed" and "exited with code 7" in cause and "crashing on purpose" in cause, cause
    assert res.failure["time"] == pytest.approx(0.3, abs=0.011)
    # the sim side's channels are written up to the failure (the ECU's died with it)
    t = pq.read_table(tmp_path / "run" / "timeseries.parquet")
    assert "vx" in t.column_names and "sensor.ax" in t.column_names
    assert t.column("t").to_numpy()[-1] >= 0.29


def test_a_silent_ecu_fails_the_run_after_the_reply_timeout():
    s = _coast(estimators=[{"name": "plugins_for_tests:Faulty", "id": "bad", "call_timeout": 120.0,
                            "options": {"fault": "sleep", "at": 0.3}}])
    t0 = time.monotonic()
    res = vehsim.run(s, ecu="udp", ecu_options=RemoteOptions(reply_timeout=1.0))
    assert res.status == "failed" and "no reply" in res.failure["cause"] and "within 1 s" in res.failure["cause"]
    assert res.failure["time"] == pytest.approx(0.3, abs=0.011)
    assert time.monotonic() - t0 < 30.0       # bounded: it never waits for the 120 s call


def test_a_server_for_another_scenario_is_refused_naming_what_differs():
    server = subprocess.Popen([sys.executable, "-m", "vehsim", "ecu-serve", str(COAST), "--set", "seed=2",
                               "--set", "duration=1.0", "--set", "speed_kph=50", "--port", "0"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = server.stdout.readline()
        assert line.startswith("vehsim ecu-serve: listening on 127.0.0.1:"), line
        port = int(line.rsplit(":", 1)[1])
        res = vehsim.run(_coast(), ecu=f"udp://127.0.0.1:{port}")
        assert res.status == "failed" and "seed (sim 1, ECU 2)" in res.failure["cause"], res.failure
        server.send_signal(signal.SIGINT)      # Ctrl-C ends it cleanly
        assert server.wait(timeout=10) == 0
    finally:
        if server.poll() is None:
            server.kill()
            server.wait()


def test_realtime_paces_the_run_and_counts_every_command():
    res = vehsim.run(_coast(), ecu="udp", ecu_options=RemoteOptions(realtime=True))
    assert res.ok, res.failure
    link = res.metrics["ecu_link"]
    assert link["mode"] == "realtime" and res.wall_time >= 0.97     # paced: 1 s simulated takes 1 s
    # every command is applied, late, lost or overtaken, or still on its way
    assert link["commands"] == link["applied"] + link["late"] + link["lost"] + link["overtaken"] + \
        link["pending_at_end"]
    assert link["frames_sent"] == 100 and link["replies"] + link["unanswered"] <= 100
    assert link["replies"] >= 90     # loopback, a 100 Hz stack: nearly all come back
