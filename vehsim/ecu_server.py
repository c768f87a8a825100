"""``vehsim ecu-serve``: the ECU stack of a scenario in its own process, answering over UDP.

The server binds 127.0.0.1 only (a controller-in-the-loop link on one machine, never a
network service), loads the scenario and, for each HELLO whose scenario identity matches its
own, builds a fresh :class:`vehsim.ecu_loop.EcuStack` (the same stack an in-process run
uses) and answers each FRAME with ``stack.tick``: the driver's demand and, when the last
layer ran, the actuator command. A request repeated with the same seq (the simulator resends
when a reply is late) gets the cached reply without running anything again. A plug-in error
becomes an ERROR message; the stack's logs stay for the FETCH requests that follow, so the
run directory still gets the ECU's channels up to the failure. Message format:
:mod:`vehsim.ecu_protocol`.

It prints ``vehsim ecu-serve: listening on 127.0.0.1:PORT`` first (flushed: a parent reads
the port), ends cleanly on Ctrl-C, after one session with ``--once``, and when its parent
process is gone with ``--parent PID`` (the child of ``vehsim run --ecu udp`` never outlives it).
"""

from __future__ import annotations

import gc
import json
import os
import signal
import socket
import sys
import time

from vehsim import ecu_protocol as p
from vehsim.ecu_loop import EcuStack, PluginError
from vehsim.errors import ConfigError

DEFAULT_PORT = 47800
POLL_S = 0.5            # s between checks of the parent while no request comes
# s the server busy-polls for the next request before it blocks: a process woken from a
# blocking recv every tick runs its first microseconds on a cold, clocked-down core (measured:
# the stack's compute 5.4 ms a tick against 3.5 in process); spinning keeps its core warm
SPIN_S = 0.05


class _Session:
    """One simulator's run: its address, nonce, stack and the last reply (by seq)."""

    def __init__(self, addr, nonce: str, stack: EcuStack | None):
        self.addr, self.nonce, self.stack = addr, nonce, stack
        self.reply: tuple[int, int, bytes] | None = None   # (type, seq, datagram) of the last reply
        self.hello_reply: bytes = b""                      # for a HELLO resent while the stack was built
        self.failed: bytes | None = None                   # the ERROR payload every frame gets after one
        self.blob: tuple[tuple, bytes] | None = None       # (key, bytes) of the blob being fetched
        self.realtime = False                              # the simulator paces to the wall clock
        self.skipped = 0                                   # real time: stale frames not run

    def close(self) -> None:
        if self.stack is not None:
            self.stack.close()


class EcuServer:
    """Serves ``scenario``'s ECU stack on ``sock`` (bound to 127.0.0.1)."""

    def __init__(self, scenario, sock: socket.socket, *, once: bool = False, parent: int | None = None):
        self.scenario, self.sock, self.once, self.parent = scenario, sock, once, parent
        self.identity = p.scenario_identity(scenario)
        self.session: _Session | None = None
        self.done = False
        self._queued: list = []     # datagrams read ahead while looking for a newer frame

    def serve(self) -> None:
        self.sock.settimeout(POLL_S)
        try:
            while not self.done:
                try:
                    data, addr = self._queued.pop(0) if self._queued else self._receive()
                    if self.session is not None and self.session.realtime:
                        data, addr = self._newest_frame(data, addr)
                except TimeoutError:
                    if self.parent is not None and os.getppid() != self.parent:
                        break       # the simulator that started us is gone
                    continue
                except ConnectionError:     # an ICMP error of an earlier reply: the peer went away
                    continue
                reply = self._answer(data, addr)
                if reply is not None:
                    self.sock.sendto(reply, addr)
        finally:
            if self.session is not None:
                self.session.close()

    def _newest_frame(self, data: bytes, addr):
        """Real time: of the frames already waiting, only the newest is run (a real ECU samples
        its inputs when it is free: after an overrun, stale frames would only make every later
        reply late too, and their commands are dropped anyway). Anything else keeps its order."""
        self.sock.setblocking(False)
        try:
            while p.peek_type(data) == p.FRAME:
                try:
                    nxt = self.sock.recvfrom(p.MAX_DATAGRAM)
                except BlockingIOError:
                    break
                if p.peek_type(nxt[0]) != p.FRAME or nxt[1] != addr:
                    self._queued.append(nxt)
                    break
                self.session.skipped += 1
                data, addr = nxt
        finally:
            self.sock.settimeout(POLL_S)
        return data, addr

    def _receive(self):
        """The next datagram: in a real-time session busy-polled for ``SPIN_S`` first, then a
        blocking receive (POLL_S)."""
        if self.session is None or not self.session.realtime:
            return self.sock.recvfrom(p.MAX_DATAGRAM)
        end = time.perf_counter() + SPIN_S
        self.sock.setblocking(False)
        try:
            while time.perf_counter() < end:
                try:
                    return self.sock.recvfrom(p.MAX_DATAGRAM)
                except BlockingIOError:
                    continue
        finally:
            self.sock.settimeout(POLL_S)
        return self.sock.recvfrom(p.MAX_DATAGRAM)

    def _answer(self, data: bytes, addr) -> bytes | None:
        try:
            msg = p.unpack(data)
        except p.LinkError as exc:
            return p.pack(p.Message(p.ERROR, 0, payload=p.error_payload(p.E_LINK, f"ECU server: {exc}")))
        s = self.session
        if msg.type == p.HELLO:
            return self._hello(msg, addr)
        if s is None or s.addr != addr:
            return self._error(msg, "no session: send HELLO first (the ECU server restarted, or "
                                    "another simulator took it over)")
        if s.reply is not None and s.reply[1] == msg.seq and s.reply[0] == msg.type:
            return s.reply[2]       # a resent request: the same reply, nothing run twice
        try:
            reply = self._handle(s, msg)
        except p.LinkError as exc:
            reply = self._error(msg, str(exc))
        s.reply = (msg.type, msg.seq, reply)
        return reply

    def _error(self, msg: p.Message, text: str, code: int = p.E_LINK) -> bytes:
        return p.pack(p.Message(p.ERROR, msg.seq, msg.step, payload=p.error_payload(code, text)))

    def _hello(self, msg: p.Message, addr) -> bytes:
        try:
            hello = json.loads(msg.payload)
            nonce, parts = str(hello["session"]), dict(hello["parts"])
            dt, rows = float(hello["dt"]), int(hello["rows"])
        except (ValueError, KeyError, TypeError) as exc:
            return self._error(msg, f"bad HELLO payload: {exc}")
        s = self.session
        if s is not None and s.addr == addr and s.nonce == nonce:
            return s.hello_reply    # the HELLO resent while the stack was being built
        if s is not None:
            s.close()
        self.session = None
        differs = p.identity_difference(self.identity, parts)
        if differs:
            return self._error(msg, f"the ECU server runs another scenario: {differs}; start "
                                    f"it with the same scenario and --set overrides")
        stack = EcuStack(self.scenario, dt, rows)
        s = self.session = _Session(addr, nonce, stack)
        s.realtime = hello.get("mode") == "realtime"
        try:
            stack.reset()
        except (PluginError, ConfigError) as exc:
            s.failed = p.error_payload(p.E_PLUGIN, str(exc))
            reply = p.pack(p.Message(p.ERROR, msg.seq, payload=s.failed))
        else:
            # what the build allocated is kept for the session: the collector need not walk it
            # at every tick (a full collection costs milliseconds, a real-time tick has ten)
            gc.collect()
            gc.freeze()
            reply = p.pack(p.Message(p.HELLO_ACK, msg.seq, payload=p.chunk_payload(p.INFO, self._info(), 0)))
        s.reply, s.hello_reply = (msg.type, msg.seq, reply), reply
        return reply

    def _info(self) -> bytes:
        stack = self.session.stack
        return p.json_blob({"tick_every": stack.tick_every, "units": stack.units, "pid": os.getpid(),
                            "logs": [[log.prefix, list(log.names)] for log in stack.logs()]})

    def _handle(self, s: _Session, msg: p.Message) -> bytes:
        stack = s.stack
        if msg.type == p.FRAME:
            if s.failed is not None:
                return p.pack(p.Message(p.ERROR, msg.seq, msg.step, payload=s.failed))
            frame = p.read_frame(msg)
            if frame.steering_wheel_angle == stack.demand.steering_wheel_angle:
                # the driver's own value object, as the in-process frame carries it
                frame = _with_swa(frame, stack.demand.steering_wheel_angle)
            t0 = time.perf_counter_ns()
            try:
                command = stack.tick(msg.step, frame)
            except PluginError as exc:
                s.failed = p.error_payload(p.E_PLUGIN, str(exc))
                return p.pack(p.Message(p.ERROR, msg.seq, msg.step, payload=s.failed))
            payload, flags = p.command_payload(stack.demand, command, (time.perf_counter_ns() - t0) * 1e-3)
            return p.pack(p.Message(p.COMMAND, msg.seq, msg.step, flags, payload))
        if msg.type == p.FETCH:
            what, index, start, stop = p.read_fetch(msg)
            key = (what, start, stop)
            if s.blob is None or s.blob[0] != key:
                s.blob = (key, self._blob(what, start, stop))
            return p.pack(p.Message(p.CHUNK, msg.seq, payload=p.chunk_payload(what, s.blob[1], index)))
        if msg.type == p.DROP:
            stack.drop_before(msg.step)
            s.blob = None
            return p.pack(p.Message(p.ACK, msg.seq, msg.step))
        if msg.type == p.BYE:
            s.close()
            self.done = self.once
            return p.pack(p.Message(p.ACK, msg.seq))
        raise p.LinkError(f"the ECU server does not take {msg.name} messages")

    def _blob(self, what: int, start: int, stop: int) -> bytes:
        stack = self.session.stack
        if what == p.INFO:
            return self._info()
        if what == p.LOG:
            return p.log_blob(stack.logs(), start, stop)
        if what == p.TIMING:
            return p.json_blob(stack.timing())
        raise p.LinkError(f"FETCH of unknown blob {what} (1 INFO, 2 LOG, 3 TIMING)")


def _with_swa(frame, swa):
    import dataclasses
    return dataclasses.replace(frame, steering_wheel_angle=swa)


def bind(port: int) -> socket.socket:
    """A UDP socket on 127.0.0.1:``port`` (0: any free port); ConfigError if taken."""
    if not 0 <= port <= 65535:
        raise ConfigError("vehsim ecu-serve", "--port", port, "allowed [0, 65535] (0: any free port)")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(("127.0.0.1", port))
    except OSError as exc:
        sock.close()
        raise ConfigError("vehsim ecu-serve", "--port", port, f"a free UDP port on 127.0.0.1 ({exc.strerror})") from None
    return sock


def serve(scenario, port: int = DEFAULT_PORT, *, once: bool = False, parent: int | None = None) -> int:
    """Run the server until Ctrl-C (or one session with ``once``); returns the exit code."""
    sock = bind(port)
    # Ctrl-C and SIGTERM stop it cleanly even where it was started with SIGINT ignored (a
    # background job of a non-interactive shell inherits that, and Python then installs no
    # KeyboardInterrupt handler)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    print(f"vehsim ecu-serve: listening on 127.0.0.1:{sock.getsockname()[1]}", flush=True)
    try:
        EcuServer(scenario, sock, once=once, parent=parent).serve()
    except KeyboardInterrupt:
        print("vehsim ecu-serve: stopped", file=sys.stderr)
    finally:
        sock.close()
    return 0
