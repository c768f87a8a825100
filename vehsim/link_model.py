"""The command path from the ECU to the actuators: latency, jitter and loss (``[ecu.link]``).

A scenario's ``[ecu.link]`` table models the network between the ECU and the actuators::

    [ecu.link]
    latency_ms = 5.0       # fixed delay sensor frame -> command applied [ms], >= 0
    jitter_ms = 2.0        # extra random delay [ms], >= 0 (seeded)
    jitter = "uniform"     # uniform on [0, jitter_ms], or "normal": |N(0, jitter_ms)| cut at 3 jitter_ms
    loss = 0.01            # probability a command is lost [-], 0..1 (the previous one is held)
    seed = 7               # default: the scenario seed
    mode = "lockstep"      # or "realtime"; only over UDP (vehsim.ecu_remote)

The model is the plant side's, so it acts identically whether the ECU runs in-process or in
another process over UDP (:mod:`vehsim.ecu_remote`): a latency sweep can run in-process, and
lock-step UDP stays bit-identical to it. The command the ECU computed from the sensor frame of
step ``s`` arrives at step ``s + ceil(delay / dt)`` and is applied there (it acts from the
next step, as an undelayed one does from ``s + 1``); the run loop stops MuJoCo's own loop at
that step (:meth:`CommandLink.steps_until_arrival`). Commands arrive in order: one overtaken
by a newer one that arrives no later is dropped. Over UDP in real time a command must also
be *received* by the next ECU tick (else it is dropped late); the modelled delay counts from
its reception.

Recorded when the link is active (a delay or loss is modelled, or the ECU is remote):
``link.delivered`` [-] (at the step of each command's sensor frame: 1 if it reached the
actuators, 0 if lost, late or overtaken) and ``link.age_ms`` [ms] (when a command is
applied: the time since its sensor frame). A command still pending when a disk-recorded
run (:mod:`vehsim.recording`) writes a 30 s chunk keeps the ``delivered`` it had then.
With the defaults (no delay, no loss) in-process nothing changes and nothing is recorded.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from vehsim.config import param
from vehsim.signal_log import SignalLog

JITTER_CUT = 3.0      # a normal jitter is cut at this many jitter_ms: the delay stays bounded
MODES = ("lockstep", "realtime")


@dataclass(frozen=True, kw_only=True)
class LinkSpec:
    """``[ecu.link]``: the command path's delay and loss (see the module docstring)."""

    latency_ms: float = param(0.0, unit="ms", lo=0.0, hi=1000.0,
                              doc="fixed delay from the sensor frame to the command applied")
    jitter_ms: float = param(0.0, unit="ms", lo=0.0, hi=1000.0, doc="extra random delay (seeded)")
    jitter: str = param("uniform", choices=("uniform", "normal"),
                        doc="uniform on [0, jitter_ms], or |N(0, jitter_ms)| cut at 3 jitter_ms")
    loss: float = param(0.0, lo=0.0, hi=1.0, doc="probability a command is lost (the previous is held)")
    seed: int | None = param(None, lo=0, hi=2**32 - 1, doc="default: the scenario seed")
    mode: str = param("lockstep", choices=MODES,
                      doc="over UDP: the sim waits for each reply (lockstep), or runs to the wall clock")

    @property
    def modelled(self) -> bool:
        """Whether any delay or loss is modelled (then link.* channels are recorded)."""
        return self.latency_ms > 0.0 or self.jitter_ms > 0.0 or self.loss > 0.0

    def max_delay_ms(self) -> float:
        """The longest delay the model draws [ms]."""
        return self.latency_ms + self.jitter_ms * (1.0 if self.jitter == "uniform" else JITTER_CUT)


def delay_steps(delay_s: float, dt: float) -> int:
    """Physics steps [-] until a command ``delay_s`` [s] late arrives: the first step boundary
    at or after its arrival (the tolerance keeps 5 ms / 1 ms at 5 steps, not 6)."""
    return max(math.ceil(delay_s / dt - 1e-9), 0)


class CommandLink:
    """Carries ECU commands to the actuators with the modelled delay and loss, in order.

    ``apply(command)`` sets the actuators; :meth:`send` hands over a command computed from the
    sensor frame of step ``frame_step`` and received (sim side) at step ``received``;
    :meth:`deliver` applies those that have arrived by a step. ``record``: keep the link.*
    channels (``capacity``: commands per recording chunk, as a SignalLog's).
    """

    def __init__(self, spec: LinkSpec, dt: float, seed: int, tick_every: int, capacity: int,
                 apply, *, record: bool, deadline_steps: int | None = None):
        self.spec, self.dt, self.apply, self.record = spec, dt, apply, record
        self.deadline = deadline_steps      # real time: received at most this many steps late
        self._immediate = not spec.modelled and deadline_steps is None and not record
        self.seed = spec.seed if spec.seed is not None else seed
        self.rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0x11A4]))
        self._pending: deque[tuple[int, int, object]] = deque()    # (arrival, frame step, command)
        self.counts = {"commands": 0, "lost": 0, "late": 0, "overtaken": 0, "applied": 0}
        spare = delay_steps(spec.max_delay_ms() * 1e-3, dt) // max(tick_every, 1) + 2
        size = capacity // max(tick_every, 1) + 2 + spare
        self.sent_log = SignalLog("link", ("delivered",), size)
        self.applied_log = SignalLog("link", ("age_ms",), size)
        self.units = {"link.delivered": "-", "link.age_ms": "ms"} if record else {}

    def _delay(self) -> tuple[bool, int]:
        """(lost, delay in steps) of the next command: two draws per command, always, so the
        stream stays aligned whatever the outcome."""
        spec = self.spec
        if not spec.modelled:
            return False, 0
        u_loss = self.rng.random()
        if spec.jitter == "uniform":
            extra = spec.jitter_ms * self.rng.random()
        else:
            extra = min(abs(self.rng.standard_normal()) * spec.jitter_ms, JITTER_CUT * spec.jitter_ms)
        return u_loss < spec.loss, delay_steps((spec.latency_ms + extra) * 1e-3, self.dt)

    def send(self, frame_step: int, command, received: int | None = None) -> None:
        """A command from the frame of ``frame_step``, received at step ``received`` (default:
        at once, lock-step); it arrives after the modelled delay, or is lost or late."""
        counts = self.counts
        counts["commands"] += 1
        if self._immediate:         # nothing modelled, nothing recorded: applied at once
            self.apply(command)
            counts["applied"] += 1
            return
        received = frame_step if received is None else received
        if self.deadline is not None and received - frame_step > self.deadline:
            self._note(frame_step, 0.0, "late")
            return
        lost, steps = self._delay()
        if lost:
            self._note(frame_step, 0.0, "lost")
            return
        arrival = received + steps
        while self._pending and self._pending[-1][0] >= arrival:   # overtaken: arrives in order
            _, old_step, _ = self._pending.pop()
            self.counts["overtaken"] += 1
            if self.record:
                self.sent_log.set(old_step, 0, 0.0)
        self._pending.append((arrival, frame_step, command))
        self._note(frame_step, 1.0, None)

    def _note(self, frame_step: int, delivered: float, why: str | None) -> None:
        if why is not None:
            self.counts[why] += 1
        if self.record:
            self.sent_log.add(frame_step, np.array([delivered]))

    def steps_until_arrival(self, k: int, steps: int) -> int:
        """``steps`` cut so that the run stops at the next pending arrival (``k``: steps done;
        stopping after step a means k + steps = a + 1)."""
        if self._pending:
            return max(min(steps, self._pending[0][0] - k + 1), 1)
        return steps

    def deliver(self, step: int) -> None:
        """Apply, in order, every command that has arrived by ``step``."""
        pending = self._pending
        while pending and pending[0][0] <= step:
            _, frame_step, command = pending.popleft()
            self.apply(command)
            self.counts["applied"] += 1
            if self.record:
                self.applied_log.add(step, np.array([(step - frame_step) * self.dt * 1e3]))

    def columns(self, start: int, stop: int) -> dict[str, np.ndarray]:
        if not self.record:
            return {}
        return self.sent_log.columns(start, stop) | self.applied_log.columns(start, stop)

    def drop_before(self, step: int) -> None:
        self.sent_log.drop_before(step)
        self.applied_log.drop_before(step)

    def summary(self) -> dict:
        """The model and its counts, for metrics.json (``ecu_link``)."""
        s = self.spec
        return {"latency_ms": s.latency_ms, "jitter_ms": s.jitter_ms, "jitter": s.jitter,
                "loss": s.loss, "seed": self.seed, **self.counts,
                "pending_at_end": len(self._pending)}
