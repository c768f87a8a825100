"""Road surface: a friction map and a height field in the world frame.

Frame: ISO 8855 world frame, x forward along the nominal path, y to the left, z up;
all lengths in m, angles in rad inside the code (``*_deg`` keys are converted once,
at the config edge).

A road is parsed from a TOML table (``models/roads/<name>.toml`` or an inline table in a
scenario) into frozen dataclasses, then packed into three float64 arrays that the
numba kernel :func:`road_at` reads.  The plant calls ``road_at`` per tyre contact point
every step from its own ``@njit`` code; the numpy conveniences on :class:`Road` call the
same kernel, so there is exactly one definition of "mu and z at (x, y)".

Friction: a base mu everywhere, then zones applied in file order (a later zone wins
where zones overlap): ``split`` (left/right of a line), ``step`` (x0 <= x < x1),
``rect`` and ``polygon``.

Height: the sum of zero or more components (``[height]`` for one, ``[[height]]`` for a
list): ``flat``, ``grade``, ``sine_bumps``, ``iso8608``.

The TOML schema is in :mod:`vehsim.road.schema`.

ISO 8608 tracks: ``tracks = "independent"`` (default) draws two uncorrelated profiles with
the same PSD, one under each wheel track at y_center +/- track_width/2; between the
tracks they are blended with a variance-preserving weight (cos/sin of a smoothstep
angle), so every line y = const has the ISO PSD, z is C1 in y and the tracks are
reproduced exactly outside the band.  Independent tracks excite roll and warp, which a
14-DOF model needs; real left/right coherence lies between this and ``"identical"``
(one profile for every y: pure heave/pitch), which is offered for quarter/half-car work.

Modules: :mod:`~vehsim.road.kernel` (array layout, packing, :func:`road_at`),
:mod:`~vehsim.road.iso8608` (profile generation), :mod:`~vehsim.road.primitives` (zones and
height components), :mod:`~vehsim.road.schema` (the TOML tables), :mod:`~vehsim.road.geometry`
(polygon checks and display tiling), :mod:`~vehsim.road.surface` (:class:`Road`, files).
"""

from .iso8608 import ISO8608_CLASSES, ISO8608_N0, iso8608_profile, iso8608_psd
from .kernel import road_at
from .primitives import (FrictionZone, Grade, HeightComponent, Iso8608, PolygonZone, RectZone, SineBumps,
                         SplitZone, StepZone)
from .schema import MU_MAX, MU_MIN
from .surface import Road, bundled_roads, load_road

__all__ = [
    "ISO8608_CLASSES",
    "ISO8608_N0",
    "MU_MAX",
    "MU_MIN",
    "FrictionZone",
    "Grade",
    "HeightComponent",
    "Iso8608",
    "PolygonZone",
    "RectZone",
    "Road",
    "SineBumps",
    "SplitZone",
    "StepZone",
    "bundled_roads",
    "iso8608_profile",
    "iso8608_psd",
    "load_road",
    "road_at",
]
