"""The plant: the MuJoCo car, its tyres on the road, and its actuators. It holds the truth.

One physics step is one call of MuJoCo's passive-force callback, where :func:`step_kernel`

1. on the first call of a new step, completes and stores the truth row of the previous step
   (accelerations from the CG accelerometer, actuator outputs), checks it for divergence,
   and advances every actuator state exactly once (motor lag, brake pressure, steering);
2. reads the wheel kinematics, queries the road under each wheel, evaluates the tyre model
   and writes the tyre forces and moments (and aerodynamic drag) to ``xfrc_applied``, and
   the kinematic truth channels of this step.

So a run is MuJoCo's own stepping loop (``mj_step(model, data, nstep)``) between ECU ticks,
with no Python per step: the callback is a numba cfunc (:mod:`vehsim.plant.routing`).

Contact geometry (documented approximation): the road is locally the plane through the
road point under the wheel centre with the road's normal n there. The loaded radius is the
distance from the wheel centre to that plane divided by cos(camber); the contact point lies
that far from the centre along the wheel plane's downward radial direction. Slip comes from
the velocity of that contact point moving with the wheel carrier (TYDEX point C) in the road
plane, in the wheel's heading x_w = a x n (a = spin axis) and y_w = n x x_w, and from the
wheel's absolute spin rate about a: kappa = (omega Re - Vx) / Vx with |Vx| floored at
VXLOW / 10 (its sign kept: the ISO/TYDEX convention MFeval uses, Fx flipping in reverse),
alpha = atan2(Vy, |Vx|). The Magic Formula's own low-speed branch (MFeval useMode 1xx)
blends the forces down below VXLOW; steady Magic Formula forces vanish at standstill.

The vertical tyre force depends on the previous step's Fx, Fy (MF 6.x Q_FCX/Q_FCY terms):
a one-step lag, negligible at 1 ms.

Modules: :mod:`~vehsim.plant.layout` (packed vectors shared by kernel and plant),
:mod:`~vehsim.plant.kernel` (the numba step), :mod:`~vehsim.plant.routing` (the passive
callback), :mod:`~vehsim.plant.plant` (the :class:`Plant` object).
"""

from .initial import InitialState
from .layout import BAD_QACC, BODY_ON_GROUND, NOT_FINITE, OK, ROLLOVER, RUNAWAY, STATUS_TEXT

# MuJoCo and the kernels load on first use: a submodule (vehsim.plant.step_limit, .initial)
# is importable without them (a scenario loads, and a bad one fails, in well under a second).
_LAZY = {"Plant": ".plant", "attached": ".routing", "STEP_ARRAYS": ".kernel", "advance_actuators": ".kernel",
         "finalize_row": ".kernel", "step_kernel": ".kernel", "tyre_kernel": ".kernel"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = ["BAD_QACC", "BODY_ON_GROUND", "NOT_FINITE", "OK", "ROLLOVER", "RUNAWAY", "STATUS_TEXT",
           "STEP_ARRAYS", "InitialState", "Plant", "advance_actuators", "attached", "finalize_row",
           "step_kernel", "tyre_kernel"]
