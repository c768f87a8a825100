"""Recorded rows of a signal group that updates at its own rate, held in between.

Sensors and ECU plug-ins update every few physics steps; their channels are recorded as one
row per update (with the step it happened at) and expanded to the physics rate only when
the channels are asked for (zero-order hold). A long run asks chunk by chunk
(:meth:`SignalLog.columns` over a step range) and then drops what it has written
(:meth:`SignalLog.drop_before`), so the log holds one chunk, not the whole run.
"""

from __future__ import annotations

import math

import numpy as np


class SignalLog:
    """A group's recorded rows: written when it updates, held between updates.

    Preallocated for ``capacity`` updates (those of a chunk of the run, plus the one held
    over from the chunk before), so recording costs one row copy per update.
    """

    def __init__(self, prefix: str, names: tuple[str, ...], capacity: int):
        self.prefix, self.names = prefix, names
        self._rows = np.full((max(capacity, 1), len(names)), math.nan)
        self._steps = np.zeros(max(capacity, 1), dtype=np.int64)
        self.count = 0

    @property
    def row(self) -> np.ndarray:
        """The row of the next update, to be filled in place before :meth:`commit`."""
        return self._rows[self.count]

    def commit(self, step: int) -> None:
        self._steps[self.count] = step
        self.count += 1

    def add(self, step: int, values: np.ndarray) -> None:
        self._rows[self.count] = values
        self.commit(step)

    @property
    def rows(self) -> np.ndarray:
        """The rows recorded and not yet dropped (a view)."""
        return self._rows[:self.count]

    @property
    def steps(self) -> np.ndarray:
        """The step of each recorded row (a view)."""
        return self._steps[:self.count]

    def set(self, step: int, j: int, value: float) -> bool:
        """Overwrite channel ``j`` of the row recorded at ``step`` (a value known only later);
        False when no row of that step is held any more."""
        i = int(np.searchsorted(self._steps[:self.count], step, side="right")) - 1
        if i < 0 or self._steps[i] != step:
            return False
        self._rows[i, j] = value
        return True

    def span(self, start: int, stop: int) -> tuple[int, int]:
        """The rows [lo, hi) that :meth:`columns` over steps start..stop-1 reads: the one held
        at ``start`` and those before ``stop`` (at least one row when there are rows, so a
        copy of them gives the same columns)."""
        if self.count == 0:
            return 0, 0
        lo = max(int(np.searchsorted(self._steps[:self.count], start, side="right")) - 1, 0)
        hi = max(int(np.searchsorted(self._steps[:self.count], stop, side="left")), lo + 1)
        return lo, hi

    def columns(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """Each channel for steps start..stop-1 (zero-order hold; NaN before the first update)."""
        if not self.names or stop <= start or self.count == 0:
            return {}
        pos = np.searchsorted(self._steps[:self.count], np.arange(start, stop), side="right") - 1
        rows = self._rows[np.maximum(pos, 0)]
        rows[pos < 0] = math.nan
        return {f"{self.prefix}.{name}": rows[:, j].copy() for j, name in enumerate(self.names)}

    def drop_before(self, step: int) -> np.ndarray:
        """Forget the rows no step from ``step`` on will need (all but the last one at or
        before ``step``, which holds on); returns the dropped rows (a copy)."""
        keep = max(int(np.searchsorted(self._steps[:self.count], step, side="right")) - 1, 0)
        dropped = self._rows[:keep].copy()
        n = self.count - keep
        self._rows[:n] = self._rows[keep:self.count]
        self._steps[:n] = self._steps[keep:self.count]
        self.count = n
        return dropped
