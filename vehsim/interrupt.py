"""SIGINT and SIGTERM during a run: stop at the next ECU tick, mark the run failed, write it.

A user who presses Ctrl-C, or a job scheduler that sends SIGTERM, wants the run to end, not
to lose it. While a run is guarded (:func:`guarded`), the first SIGINT or SIGTERM only sets a
flag: the run loop sees it at its next stop (an ECU tick, at most a few ms of simulated
time away), ends the run as failed ("interrupted by SIGINT"), and the outputs are written as
for any failed run. A signal that arrives while the outputs are written waits for them to be
complete. A second signal of the same kind is not deferred: it stops the process at once
(Python's default for it), and the writers' temporary files never reach their final names
(:mod:`vehsim.output`).

After the outputs are written, :func:`vehsim.run` raises :class:`RunInterrupted` (a
``KeyboardInterrupt``), so a loop over runs (a sweep, a study) stops too; the CLI turns it
into exit code 128 + signal number (130 for SIGINT, 143 for SIGTERM).

A signal the process was started with ignored (``nohup``, a background job of a
non-interactive shell) stays ignored. Only the main thread can install signal handlers; elsewhere a run is not guarded (the
signal then does what the host program decided).
"""

from __future__ import annotations

import contextlib
import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class RunInterrupted(KeyboardInterrupt):
    """A run ended by SIGINT or SIGTERM; its outputs are written. ``result`` is the run's
    :class:`vehsim.sim.RunResult` (or None if it stopped before it had one)."""

    def __init__(self, signum: int, result=None):
        super().__init__(signum)       # args = (signum,): it pickles (a sweep's worker process)
        self.signum = signum
        self.result = result

    def __str__(self) -> str:
        return f"interrupted by {signal.Signals(self.signum).name}"

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


class _Guard:
    """The flag the handlers set; ``signum`` is the first deferred signal (0: none)."""

    def __init__(self):
        self.signum = 0
        self._previous: dict[int, object] = {}

    def _handle(self, signum, frame):
        if self.signum == signum:     # the second time: the user means it
            previous = self._previous.get(signum, signal.SIG_DFL)
            signal.signal(signum, previous)
            if callable(previous):
                previous(signum, frame)
            elif signum == signal.SIGINT:
                raise KeyboardInterrupt
            else:
                raise SystemExit(128 + signum)
            return
        self.signum = self.signum or signum

    @property
    def cause(self) -> str:
        return f"interrupted by {signal.Signals(self.signum).name}"


_active: _Guard | None = None


@contextlib.contextmanager
def guarded():
    """Defer SIGINT and SIGTERM inside the block (re-entrant: an inner block shares the
    outer one's flag). Yields the guard; ``guard.signum`` is non-zero once one arrived."""
    global _active
    if _active is not None:
        yield _active
        return
    guard = _Guard()
    if threading.current_thread() is not threading.main_thread():
        yield guard
        return
    for s in SIGNALS:
        if signal.getsignal(s) is not signal.SIG_IGN:   # ignored by the parent (nohup, &): keep it so
            guard._previous[s] = signal.signal(s, guard._handle)
    _active = guard
    try:
        yield guard
    finally:
        _active = None
        for s, previous in guard._previous.items():
            signal.signal(s, previous if previous is not None else signal.SIG_DFL)
