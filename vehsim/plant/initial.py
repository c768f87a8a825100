"""Where a run starts (:class:`InitialState`): kept apart from :mod:`vehsim.plant.plant` so
that loading a scenario does not import MuJoCo."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class InitialState:
    """Where and how fast the car starts: world x, y [m], yaw [rad], forward speed [m/s]."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    speed: float = 0.0
