"""Where a value falls on a 1-D grid: the shared step of every scalar table lookup on the ECU
side (the fuzzy rule surfaces, the phase-plane table), in Python floats, as an online lookup
of a few scalars per tick wants it (numpy's element access costs ten times a list's)."""

from __future__ import annotations

import bisect


def cell(grid: list[float], value: float) -> tuple[int, int, float]:
    """(i, i + 1, the fraction of the way from grid[i] to grid[i + 1]) for ``value`` clamped to
    the ascending ``grid``; (0, 0, 0.0) for a grid of one point."""
    if len(grid) == 1:
        return 0, 0, 0.0
    if value <= grid[0]:             # comparisons, not min/max: this runs several times a tick
        return 0, 1, 0.0
    if value >= grid[-1]:
        return len(grid) - 2, len(grid) - 1, 1.0
    i = bisect.bisect_right(grid, value) - 1
    return i, i + 1, (value - grid[i]) / (grid[i + 1] - grid[i])
