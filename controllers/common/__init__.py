"""Pieces every ECU plug-in shares, defined once: references, vehicle models as pure
functions f(x, u, p), wheel-slip and tyre-load helpers."""
