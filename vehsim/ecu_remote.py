"""The simulator's side of an ECU in another process: :class:`RemoteEcu`, over UDP on loopback.

``RemoteEcu`` has the interface the run loop (:func:`vehsim.sim.simulate`) uses of an
in-process :class:`vehsim.ecu_loop.EcuStack` (reset, tick, close, columns, drop_before,
timing, units, demand, command, tick_every), so the loop does not know where the ECU runs.
Endpoints: ``"udp"`` starts ``python -m vehsim ecu-serve`` as a child process on a free port
(given the scenario exactly as resolved here, overrides included) and stops it at the end;
``"udp://127.0.0.1:PORT"`` (or ``localhost``) uses a server started elsewhere. Other hosts
are refused: this is a controller-in-the-loop link on one machine.

Lock-step (default): each FRAME waits for its COMMAND, resent every ``resend_interval`` until
``reply_timeout``; the run is bit-identical to an in-process run (all channels but wall-clock
ones: ``ecu.*``). Real time (``[ecu.link] mode = "realtime"`` or ``realtime=True``): the
plant is paced to the wall clock, frames are sent without waiting and replies are taken as
they come (:meth:`RemoteEcu.poll`); the link model drops those received after the next ECU
tick. A missing server, a child that exits, a silent ECU (``reply_timeout``) or an ERROR end
the run as failed with the time and cause; what was recorded is kept (the ECU's logs too
while it can still answer). Nothing here waits without a bound.
"""

from __future__ import annotations

import json
import math
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehsim import ecu_protocol as p
from vehsim.config import param
from vehsim.ecu_api import ActuatorCommand, DriverDemand
from vehsim.ecu_loop import PluginError
from vehsim.errors import ConfigError
from vehsim.signal_log import SignalLog
from vehsim.watchdog import DEFAULT_CALL_TIMEOUT

LOOPBACK = ("127.0.0.1", "localhost")
RTT_CHANNEL = "ecu.link.rtt_us"
STDERR_TAIL = 1500      # characters of a crashed server's stderr in the failure cause


@dataclass(frozen=True, kw_only=True)
class RemoteOptions:
    """How long the simulator waits for a remote ECU, and in which mode it runs."""

    reply_timeout: float | None = param(None, unit="s", lo=0.01, hi=3600.0,
                                        doc="per request; default: the stack's largest call_timeout + 2 s")
    hello_timeout: float = param(120.0, unit="s", lo=0.01, hi=3600.0,
                                 doc="for the server to start, import and build the plug-ins")
    resend_interval: float = param(0.2, unit="s", lo=0.001, hi=10.0, doc="lock-step: resend a request after")
    realtime: bool | None = param(None, doc="None: the scenario's [ecu.link] mode")


def parse_endpoint(text: str) -> tuple[str, int] | None:
    """(host, port) of ``udp://HOST:PORT``, None for ``udp`` (start a child server)."""
    if text == "udp":
        return None
    m = re.fullmatch(r"udp://([^:/\s]+):(\d{1,5})", text or "")
    if m is None:
        raise ConfigError("--ecu", "ecu", text, "inprocess, udp (a server started as a child) or "
                          "udp://127.0.0.1:PORT (a server started with vehsim ecu-serve)")
    host, port = m.group(1), int(m.group(2))
    if host not in LOOPBACK:
        raise ConfigError("--ecu", "ecu", text, f"the ECU link is loopback only: host 127.0.0.1 or "
                          f"localhost, not {host!r}")
    if not 1 <= port <= 65535:
        raise ConfigError("--ecu", "ecu", text, "a port in [1, 65535]")
    return "127.0.0.1", port


def default_reply_timeout(scenario) -> float:
    """The stack's largest call_timeout (the driver's is the default) + 2 s [s]."""
    stages = scenario.stack.estimators + scenario.stack.controllers
    return max([DEFAULT_CALL_TIMEOUT] + [s.call_timeout for s in stages]) + 2.0


def _stats(values: list[float]) -> dict:
    if not values:
        return {"mean": math.nan, "p99": math.nan, "max": math.nan}
    a = np.asarray(values)
    return {"mean": float(a.mean()), "p99": float(np.percentile(a, 99)), "max": float(a.max())}


class _Child:
    """``python -m vehsim ecu-serve`` on a free port, given the scenario as resolved here."""

    def __init__(self, scenario):
        self.dir = Path(tempfile.mkdtemp(prefix="vehsim-ecu-"))
        resolved = self.dir / "scenario.json"
        source = scenario.source if Path(scenario.source).is_file() else None
        try:
            resolved.write_text(json.dumps({"source": source, "data": scenario.raw}, allow_nan=True))
        except (TypeError, ValueError) as exc:
            raise ConfigError(scenario.source, "<scenario>", type(exc).__name__,
                              f"a scenario whose tables JSON can carry, to run over UDP ({exc})") from None
        self.stdout = open(self.dir / "stdout.txt", "w+b")
        self.stderr = open(self.dir / "stderr.txt", "w+b")
        # the child imports what this process imports (plug-ins named by path included)
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(os.path.abspath(q) if q else os.getcwd()
                                                          for q in sys.path))
        cmd = [sys.executable, "-m", "vehsim", "ecu-serve", source or "-", "--resolved", str(resolved),
               "--port", "0", "--once", "--parent", str(os.getpid())]
        # its own session: a Ctrl-C in the terminal reaches the simulator, which still fetches
        # the ECU's logs, then stops the child
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=self.stdout, stderr=self.stderr,
                                     env=env, start_new_session=True)

    def port(self, timeout: float, stop) -> int:
        """The port the child prints it listens on (LinkError if it exits or stays silent)."""
        end = time.monotonic() + timeout
        pattern = re.compile(rb"listening on 127\.0\.0\.1:(\d+)")
        while True:
            m = pattern.search(Path(self.stdout.name).read_bytes())
            if m:
                return int(m.group(1))
            self.check()
            if stop is not None and stop():
                raise p.LinkError(stop())
            if time.monotonic() > end:
                raise p.LinkError(f"the ECU server process did not start listening within {timeout:g} s "
                                  f"(hello_timeout)")
            time.sleep(0.02)

    def check(self) -> None:
        """LinkError naming the exit code and the end of stderr if the child has exited."""
        code = self.proc.poll()
        if code is not None:
            tail = Path(self.stderr.name).read_bytes().decode("utf-8", "replace").strip()[-STDERR_TAIL:]
            raise p.LinkError(f"the ECU server process exited with code {code}"
                              + (f"; its stderr ends: {tail}" if tail else " (no stderr output)"))

    def stop(self, graceful: bool) -> None:
        """End the child (``graceful``: it got BYE and exits by itself, given 5 s; else it is
        stuck or gone, and is terminated) and remove its files."""
        if self.proc.poll() is None:
            try:
                self.proc.wait(timeout=5.0 if graceful else 0.0)
            except subprocess.TimeoutExpired:
                self.proc.terminate()
                try:
                    self.proc.wait(timeout=2.0)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait()
        self.stdout.close()
        self.stderr.close()
        shutil.rmtree(self.dir, ignore_errors=True)


class RemoteEcu:
    """The ECU stack of ``scenario`` served over UDP (see the module docstring).

    ``rows``: steps per recording chunk (sizes the sim-side logs as EcuStack's); ``stop``: a
    callable giving a cause (a str) when the run must end while waiting (SIGINT), else None.
    """

    def __init__(self, scenario, dt: float, rows: int, endpoint: str, options: RemoteOptions | None = None,
                 stop=None):
        self.scenario, self.dt, self.rows = scenario, dt, rows
        self.address = parse_endpoint(endpoint)
        self.options = options or RemoteOptions()
        o = self.options
        self.reply_timeout = o.reply_timeout if o.reply_timeout is not None else default_reply_timeout(scenario)
        self.realtime = o.realtime if o.realtime is not None else scenario.file.ecu.link.mode == "realtime"
        self._stop = stop
        self.tick_every = 1
        self.units: dict[str, str] = {}
        self.demand, self.command = DriverDemand(), ActuatorCommand()
        self.layout: list | None = None     # [prefix, names] of the ECU's SignalLogs
        self.sock: socket.socket | None = None
        self.child: _Child | None = None
        self.alive = True                   # False once the server cannot answer any more
        self.seq = 0
        self.rtt_log = SignalLog("ecu.link", ("rtt_us",), 1)
        self._rtt: list[float] = []
        self._net: list[float] = []
        self._sent: dict[int, float] = {}   # real time: seq -> send time of frames not answered yet
        self._last_seq = 0
        self._last_heard = time.monotonic()
        self._checked = 0.0
        self.counts = {"frames_sent": 0, "replies": 0, "retransmits": 0, "discarded": 0, "skipped": 0}
        self._timing: dict | None = None

    # ---- the session ---------------------------------------------------------------------

    def reset(self) -> None:
        """Start the child (endpoint ``udp``), connect and say HELLO; PluginError when the
        stack cannot start, LinkError when the link cannot."""
        o = self.options
        if self.address is None:
            self.child = _Child(self.scenario)
            address = ("127.0.0.1", self.child.port(o.hello_timeout, self._stop))
        else:
            address = self.address
        self.endpoint = f"{address[0]}:{address[1]}"
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.connect(address)       # only the server's datagrams; a closed port is reported
        parts = p.scenario_identity(self.scenario)
        f = self.scenario.file
        hello = {"protocol": p.PROTOCOL_VERSION, "session": secrets.token_hex(8), "parts": parts,
                 "identity": p.identity_hash(parts), "dt": self.dt, "rows": self.rows,
                 "n_steps": int(round(f.duration / self.dt)), "mode": "realtime" if self.realtime else "lockstep"}
        reply = self._request(p.HELLO, json.dumps(hello).encode(), timeout=o.hello_timeout, what="HELLO")
        self._take_info(self._blob(p.INFO, reply))

    def _take_info(self, blob: bytes) -> None:
        info = json.loads(blob)
        self.tick_every, self.units, self.layout = int(info["tick_every"]), dict(info["units"]), info["logs"]
        self.units[RTT_CHANNEL] = "us"
        self.rtt_log = SignalLog("ecu.link", ("rtt_us",), self.rows // self.tick_every + 2)

    def close(self) -> None:
        """No more ticks (the session stays for the logs: :meth:`shutdown` ends it)."""

    def shutdown(self) -> None:
        """BYE, close the socket, stop the child (idempotent)."""
        said_bye = False
        if self.sock is not None:
            if self.alive:
                try:
                    said_bye = self._request(p.BYE, timeout=min(2.0, self.reply_timeout), what="BYE").type == p.ACK
                except (p.LinkError, PluginError):
                    pass
            self.sock.close()
            self.sock = None
        if self.child is not None:
            self.child.stop(graceful=said_bye)
            self.child = None

    # ---- requests --------------------------------------------------------------------------

    def _send(self, data: bytes) -> None:
        try:
            self.sock.send(data)
        except ConnectionRefusedError:
            self._refused()

    def _refused(self):
        self.alive = False
        if self.child is not None:
            self.child.check()
        raise p.LinkError(f"nothing listens on {self.endpoint} (connection refused): start "
                          f"`vehsim ecu-serve SCENARIO --port {self.endpoint.rsplit(':', 1)[1]}` first")

    def _recv(self, wait: float) -> p.Message | None:
        """The next datagram within ``wait`` [s] (None: none came)."""
        try:
            self.sock.settimeout(wait if wait > 0.0 else 0.0)    # 0: do not block
            data = self.sock.recv(p.MAX_DATAGRAM)
        except (TimeoutError, BlockingIOError):
            return None
        except ConnectionRefusedError:
            self._refused()
        return p.unpack(data)

    def _check(self) -> None:
        """LinkError if the child exited (dead) or the run is to stop (SIGINT)."""
        if self.child is not None:
            try:
                self.child.check()
            except p.LinkError:
                self.alive = False
                raise
        cause = self._stop() if self._stop is not None else None
        if cause:
            raise p.LinkError(cause)

    def _request(self, kind: int, payload: bytes = b"", step: int = 0, flags: int = 0, *,
                 timeout: float | None = None, what: str = "") -> p.Message:
        """Send a request and wait for its reply, resending it every resend_interval."""
        if not self.alive or self.sock is None:
            raise p.LinkError("the ECU server does not answer any more")
        timeout = self.reply_timeout if timeout is None else timeout
        self.seq += 1
        seq = self.seq
        data = p.pack(p.Message(kind, seq, step, flags, payload))
        start = now = time.monotonic()
        resend = start + self.options.resend_interval
        self._send(data)
        while True:
            msg = self._recv(min(resend, start + timeout) - now)
            now = time.monotonic()
            if msg is not None:
                if msg.type == p.ERROR and msg.seq in (seq, 0):
                    self._raise(msg)
                if msg.seq == seq:
                    return msg
                self.counts["discarded"] += 1       # a late reply to an earlier request
                continue
            self._check()
            if now >= start + timeout:
                self.alive = False
                raise p.LinkError(f"no reply from the ECU at {self.endpoint} to {what or p.NAMES[kind]} "
                                  f"within {timeout:g} s")
            if now >= resend:
                self._send(data)
                self.counts["retransmits"] += 1
                resend = now + self.options.resend_interval

    def _raise(self, msg: p.Message):
        code, text = p.read_error(msg)
        if code == p.E_PLUGIN:
            raise PluginError(text)
        raise p.LinkError(f"the ECU server refused: {text}")

    def _blob(self, what: int, first: p.Message | None = None, start: int = 0, stop: int = 0) -> bytes:
        """A blob, chunk by chunk (``first``: its chunk 0 when it came already)."""
        if first is None:
            first = self._request(p.FETCH, p.fetch_payload(what, 0, start, stop), what="FETCH")
        _, _, count, data = p.read_chunk(first)
        parts = [data]
        for i in range(1, count):
            _, index, _, data = p.read_chunk(self._request(p.FETCH, p.fetch_payload(what, i, start, stop),
                                                           what="FETCH"))
            parts.append(data)
        return b"".join(parts)

    # ---- ticks -----------------------------------------------------------------------------

    def tick(self, k: int, frame) -> ActuatorCommand | None:
        """Lock-step: the ECU's command for the frame of step ``k`` (None: the last layer did
        not run). Real time: send the frame, return None (replies come by :meth:`poll`)."""
        payload, flags = p.frame_payload(frame)
        if self.realtime:
            self.seq += 1
            self._sent[self.seq] = time.perf_counter()
            self.counts["frames_sent"] += 1
            self._send(p.pack(p.Message(p.FRAME, self.seq, k, flags, payload)))
            return None
        t0 = time.perf_counter()
        self.counts["frames_sent"] += 1
        msg = self._request(p.FRAME, payload, k, flags, what=f"the frame of step {k}")
        return self._took(msg, t0)

    def _took(self, msg: p.Message, t0: float) -> ActuatorCommand | None:
        if msg.type != p.COMMAND:
            raise p.LinkError(f"the ECU answered a FRAME with {msg.name}")
        demand, command, compute_us = p.read_command(msg)
        rtt = (time.perf_counter() - t0) * 1e6
        self.counts["replies"] += 1
        self._rtt.append(rtt)
        self._net.append(rtt - compute_us)
        self.rtt_log.add(msg.step, np.array([rtt]))
        self.demand = demand
        if command is not None:
            self.command = command
        return command

    def poll(self) -> list[tuple[int, ActuatorCommand]]:
        """Real time: the (frame step, command) of every reply received since the last call,
        in order; replies older than one already taken are discarded."""
        out = []
        while True:
            msg = self._recv(0.0)
            if msg is None:
                break
            if msg.type == p.ERROR:
                self._raise(msg)
            if msg.type != p.COMMAND or msg.seq <= self._last_seq or msg.seq not in self._sent:
                self.counts["discarded"] += 1
                continue
            self._last_seq = msg.seq
            self._last_heard = time.monotonic()
            t0 = self._sent.pop(msg.seq)
            for old in [s for s in self._sent if s < msg.seq]:    # overtaken: never to be taken
                del self._sent[old]
                self.counts["skipped"] += 1     # the ECU ran a newer frame instead (it was behind)
            command = self._took(msg, t0)
            if command is not None:
                out.append((msg.step, command))
        now = time.monotonic()
        if now - self._checked > self.options.resend_interval:
            self._checked = now
            self._check()
            if self._sent and now - self._last_heard > self.reply_timeout:
                self.alive = False
                raise p.LinkError(f"no reply from the ECU at {self.endpoint} within "
                                  f"{self.reply_timeout:g} s (real time)")
        return out

    # ---- what the ECU recorded -----------------------------------------------------------

    def columns(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """The ECU's channels for steps start..stop-1, rebuilt from its logs' raw rows (as an
        in-process run's), and the round-trip times; {} when the ECU cannot answer."""
        out = {}
        try:
            if self.layout is None:
                self._take_info(self._blob(p.INFO))
            rows = p.read_log_blob(self._blob(p.LOG, start=start, stop=stop), self.layout)
        except (p.LinkError, PluginError):
            rows = []
        for (prefix, names), (steps, values) in zip(self.layout or (), rows):
            log = SignalLog(prefix, tuple(names), len(steps))
            for step, row in zip(steps, values):
                log.add(int(step), row)
            out |= log.columns(start, stop)
        return out | self.rtt_log.columns(start, stop)

    def drop_before(self, step: int) -> None:
        self.rtt_log.drop_before(step)
        try:
            self._request(p.DROP, step=step, what="DROP")
        except (p.LinkError, PluginError):
            pass

    def timing(self) -> dict[str, dict]:
        if self._timing is None:
            try:
                self._timing = json.loads(self._blob(p.TIMING))
            except (p.LinkError, PluginError):
                self._timing = {}
        return self._timing

    def stats(self) -> dict:
        """The link's counts and round-trip times [us], for metrics.json (``ecu_link``)."""
        return {"transport": "udp", "endpoint": getattr(self, "endpoint", None),
                "server": "child" if self.address is None else "external",
                "mode": "realtime" if self.realtime else "lockstep", **self.counts,
                "unanswered": len(self._sent), "reply_timeout_s": self.reply_timeout,
                "rtt_us": _stats(self._rtt), "rtt_minus_compute_us": _stats(self._net)}


class RealTimePacer:
    """Holds the run to the wall clock: step k is reached no earlier than k dt after start."""

    def __init__(self, dt: float, tick_every: int):
        self.dt, self.slack = dt, tick_every * dt
        self.t0 = time.perf_counter()
        self.overruns, self.behind_max = 0, 0.0

    def wait(self, step: int) -> None:
        target = self.t0 + step * self.dt
        now = time.perf_counter()
        if now < target:
            time.sleep(target - now)
            return
        behind = now - target
        self.behind_max = max(self.behind_max, behind)
        if behind > self.slack:
            self.overruns += 1      # the plant fell behind the wall clock by more than an ECU period

    def summary(self) -> dict:
        return {"overruns": self.overruns, "behind_max_ms": self.behind_max * 1e3}
