"""A closed test loop for soak runs: a stadium with an ISO 3888-1 double lane change on
each straight, driven for as many laps as the run lasts.

The straights are the double lane change's reference path (``lead_in`` m, the 110 m course,
``run_out`` m; :mod:`vehsim.manoeuvres.iso3888`), the ends semicircles of ``radius``;
counterclockwise, the lane changes towards the loop's inside. Start at (x0, y0) heading +x.
"""

from __future__ import annotations

import numpy as np

ISO3888_1_LENGTH = 110.0   # m, the course's sections 15 + 30 + 25 + 25 + 15 (ISO 3888-1 Table 1)


def dlc_loop_path(dlc_path: np.ndarray, radius: float, laps: int, ds: float) -> np.ndarray:
    """(N, 2) world path [m]: ``laps`` laps of the stadium built on ``dlc_path`` (the double
    lane change's reference path, (M, 2), from its start along +x; lateral offsets are kept),
    semicircles of ``radius`` [m] between the straights, vertices every ``ds`` m of arc."""
    if radius <= 0 or laps < 1 or ds <= 0 or len(dlc_path) < 2:
        raise ValueError(f"need radius > 0 m, laps >= 1, ds > 0 m and a path; got {radius}, {laps}, {ds}")
    p = np.asarray(dlc_path, dtype=float)
    start = p[0]
    straight = p[:-1] - start                               # from (0, 0) along +x
    length = p[-1, 0] - start[0]
    phi = np.arange(0.0, np.pi * radius, ds) / radius       # a half turn, counterclockwise
    turn_out = np.stack([length + radius * np.sin(phi), radius * (1.0 - np.cos(phi))], axis=1)
    back = np.stack([length - straight[:, 0], 2.0 * radius - straight[:, 1]], axis=1)
    turn_in = np.stack([-radius * np.sin(phi), radius * (1.0 + np.cos(phi))], axis=1)
    lap = np.concatenate([straight, turn_out, back, turn_in])
    return np.concatenate([lap] * laps + [straight[:1]]) + start


def lap_length(dlc_length: float, radius: float) -> float:
    """Length of one lap [m] (straights measured along x)."""
    return 2.0 * dlc_length + 2.0 * np.pi * radius
