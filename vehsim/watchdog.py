"""A time limit on plug-in calls that costs the call nothing: a watchdog thread interrupts it.

The caller marks a call with one attribute write (``deadline`` = the ``perf_counter_ns`` it
reads anyway to time the call, plus the limit) and clears it after the call: no syscall, no
timer per call. A daemon thread wakes every ``period`` s and, when the marked
call has run longer than its limit, sends SIGALRM to the main thread. Its handler raises
:class:`CallTimeout` inside the call: a sleeping plug-in wakes (``time.sleep`` is
interrupted), a looping one stops at its next bytecode. C code that never returns to the
interpreter is interrupted only when it does.

Signals can only be handled in the main thread: elsewhere :meth:`Watchdog.start` does
nothing and the limit is not enforced (``enforced`` is False). The previous SIGALRM handler
is restored by :meth:`Watchdog.stop`; a SIGALRM the watchdog did not send goes to it.
"""

from __future__ import annotations

import signal
import threading
import time

DEFAULT_CALL_TIMEOUT = 10.0   # s: generous, a first call may import heavy libraries (simpful 1.5 s)


class CallTimeout(BaseException):
    """Raised inside a plug-in call that outlived its limit (a BaseException, so that a
    plug-in's ``except Exception`` does not swallow it)."""


class Watchdog:
    """Interrupts the marked call of the main thread when it runs past its ``deadline``."""

    __slots__ = ("period", "deadline", "enforced", "_sent", "_previous", "_stop", "_thread")

    def __init__(self, period: float = 0.05):
        self.period = period    # s between checks: the limit is enforced to within this
        self.deadline = 0       # perf_counter_ns by which the marked call must end; 0: none
        self.enforced = False
        self._sent = False      # a SIGALRM of ours is on its way
        self._previous = None
        self._stop: threading.Event | None = None
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Install the SIGALRM handler and start the thread (main thread only; idempotent)."""
        if self._thread is not None or threading.current_thread() is not threading.main_thread():
            return
        self._previous = signal.signal(signal.SIGALRM, self._on_alarm)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, args=(self._stop,), daemon=True,
                                        name="vehsim-plugin-watchdog")
        self._thread.start()
        self.enforced = True

    def stop(self) -> None:
        """Stop the thread and restore the previous handler (idempotent)."""
        if self._thread is None:
            return
        self.deadline = 0
        self._stop.set()
        self._thread.join()
        self._thread = None
        # None: a handler not installed from Python, which cannot be put back
        signal.signal(signal.SIGALRM, signal.SIG_DFL if self._previous is None else self._previous)
        self.enforced = False

    def overdue(self) -> bool:
        deadline = self.deadline
        return deadline != 0 and time.perf_counter_ns() > deadline

    def _watch(self, stop: threading.Event) -> None:
        main = threading.main_thread().ident
        while not stop.wait(self.period):
            if self.overdue():
                self._sent = True
                signal.pthread_kill(main, signal.SIGALRM)

    def _on_alarm(self, signum, frame) -> None:
        if self._sent:
            self._sent = False
            # still the call the watchdog saw, not one that ended since; a plug-in that
            # swallows the exception is interrupted again a period later
            if self.overdue():
                raise CallTimeout
            return
        previous = self._previous
        if callable(previous):
            previous(signum, frame)
        elif previous == signal.SIG_DFL:    # what SIGALRM would have done without us
            signal.signal(signal.SIGALRM, signal.SIG_DFL)
            signal.raise_signal(signal.SIGALRM)
