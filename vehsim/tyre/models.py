"""Choosing the tyre model of a run: steady Magic Formula, transient MF, Dahl or LuGre.

Every model takes the same .tir file (geometry, vertical law, effective radius, and for the
MF models the force coefficients) and gives the same channels. A scenario picks one with

    [tyre]
    model = "lugre"            # mf | mf_transient | dahl | lugre | lugre_distributed
    lugre_set = "dry_asphalt"  # shape of the LuGre curve (models/tyres/lugre_sets.toml)
    # dahl = { sigma0_x = 400.0, ... }      transient = { k_vlow0 = 2000.0, ... }

Road friction sets the level for all of them: the MF friction scales by mu_road / mu_test,
the LuGre Stribeck curve g by the same factor (the set's own surface is the test surface),
and the Dahl Coulomb force is mu_road Fz.

Lateral LuGre stiffness (``lugre_lateral = "tir"``, the default): the set's curve g is a
longitudinal fit (Burckhardt), its sigma0_y only a copy of sigma0_x, which made the LuGre car
corner on about 2.2 times the Magic Formula's cornering stiffness (step steer: 5.5 m/s^2
against 4.0). So sigma0_y is fitted to the vehicle's .tir when the scenario is built: least
squares of the form's closed-form steady Fy/Fz (lumped or distributed) against the MF's
pure-slip Fy/Fz at FNOMIN, Vx = 20 m/s (the sets' fit speed), with
the MF's friction scaled to the set's longitudinal peak (the set is the road: on wet asphalt
the target is the .tir's tyre with its friction scaled down, cornering stiffness kept).
The fit covers the handling range, alpha up to where the MF reaches half its peak (FIT_SHARE),
not the whole curve to the peak: one parameter cannot give both the MF's slope at zero and its shape
(the LuGre curve bends from the start), and a fit to the peak left the step-steer car 11 %
too quick. ev_225_55R17 on dry_asphalt, LuGre against MF at 0.5, 1, 2, 3, 5 deg: lumped
+16, +7, -6, -12, -12 %; distributed +9, +5, -4, -7, -4 %. The MF's cornering stiffness
per unit load falls with load (ev_225_55R17: 20.0 /rad at 2.4 kN, 16.0 at 4.5 kN), which is
much of a car's understeer; the LuGre forms are forces per unit load, so sigma0_y is scaled
per wheel as (Fz / FNOMIN)^-q, q fitted to |Kya| / Fz over 0.5-1.5 FNOMIN (0.41 for
ev_225_55R17). The peak stays the set's g (isotropic, one friction curve for both
directions): 1.04 lumped, 1.11 distributed against the MF's 1.00 on that tyre. Step steer
(80 km/h, seed000_ev): steady ay 4.26 / 4.28 m/s^2 against the MF's 4.00 (before: 5.35).
``lugre_lateral = "set"`` keeps the set's sigma0_y.

The Dahl tyre has no slip stiffness at all: its steady force is Coulomb friction mu Fz along
the slip velocity at any slip, so any slip angle gives the full friction and no parameters
can give it the MF's cornering. It is a model for standstill and longitudinal transients;
:func:`handling_warning` says so when a scenario steers with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from vehsim.config import param
from vehsim.errors import ConfigError
from vehsim.tyre.dahl import DAHL_N_STATE, DahlTyreParams
from vehsim.tyre.lugre import LUGRE_LUMPED_N_STATE, LuGreTyreParams, load_lugre_sets, steady_curve
from vehsim.tyre.magic_formula import MagicFormulaTyre, cornering_stiffness
from vehsim.tyre.model_names import TYRE_MODEL_USE, TYRE_MODELS  # noqa: F401  (re-exported)
from vehsim.tyre.transient import MFT_N_STATE, TransientParams


@dataclass(frozen=True, kw_only=True)
class TyreChoice:
    """The ``[tyre]`` table of a scenario (or just a file name string)."""

    file: str = param("", doc="tyre property file; default: the vehicle's")
    model: str = param("mf", choices=TYRE_MODELS)
    lugre_set: str = param("dry_asphalt", doc="LuGre parameter set (models/tyres/lugre_sets.toml)")
    lugre_lateral: str = param("tir", choices=("tir", "set"),
                               doc="LuGre sigma0_y: fitted to the .tir's lateral curve at FNOMIN, or the set's")
    dahl: DahlTyreParams = field(default_factory=DahlTyreParams)
    transient: TransientParams = field(default_factory=TransientParams)


@dataclass(frozen=True)
class TyreModel:
    """The resolved model: its name, parameter vector and per-wheel state size."""

    name: str = "mf"
    params: np.ndarray = field(default_factory=lambda: np.zeros(1))
    state_size: int = 0

    def vector(self) -> np.ndarray:
        return np.ascontiguousarray(self.params, dtype=np.float64)


FIT_VX = 20.0          # m/s, speed of the lateral fit (as the sets' longitudinal fit)
FIT_SHARE = 0.5        # fit alpha from 0 to where the MF's Fy reaches this share of its peak


def lateral_lugre(lugre: LuGreTyreParams, tyre: MagicFormulaTyre, distributed: bool) -> LuGreTyreParams:
    """The set with sigma0_y [1/m] fitted to the .tir's pure lateral slip curve and its load
    exponent (module docstring): least squares over alpha up to FIT_SHARE of the MF's peak
    at FNOMIN and FIT_VX."""
    form = "distributed" if distributed else "lumped"
    fz, slip = tyre.fnomin, np.linspace(0.0, 1.0, 101)
    # The set's road: the MF's friction scaled to the set's longitudinal peak (the MF keeps
    # its cornering stiffness under a friction scale, as on a real wetter road).
    level = (np.abs(steady_curve(lugre, form, slip, FIT_VX, "x")).max()
             / np.abs(tyre.evaluate(fz, slip, 0.0, 0.0, 0.0, FIT_VX, use_mode=111)["Fx"]).max() * fz)
    alpha = np.radians(np.linspace(0.0, 30.0, 121))
    mf = np.abs(tyre.evaluate(fz, 0.0, alpha, 0.0, 0.0, FIT_VX, use_mode=111, mu_scale_y=level)["Fy"]) / fz
    n = int(np.argmax(mf >= FIT_SHARE * mf.max())) + 1
    tan_a, ref = np.tan(alpha[:n]), mf[:n]

    def cost(log_sigma0):
        trial = replace(lugre, sigma0_y=math.exp(log_sigma0))
        return float(np.sum((np.abs(steady_curve(trial, form, tan_a, FIT_VX, "y")) - ref) ** 2))

    from scipy.optimize import minimize_scalar   # 0.3 s of import: only when fitting

    fit = minimize_scalar(cost, bounds=(0.0, math.log(1e4)), method="bounded", options={"xatol": 1e-4})
    # Load sensitivity: |Kya| / Fz ~ Fz^-q over 0.5-1.5 FNOMIN (least squares in logs).
    loads = fz * np.linspace(0.5, 1.5, 11)
    per_load = cornering_stiffness(tyre, loads) / loads
    q = -float(np.polyfit(np.log(loads / fz), np.log(per_load), 1)[0])
    return replace(lugre, sigma0_y=round(math.exp(fit.x), 2), load_exponent_y=round(q, 4), fz_ref=fz)


def resolve_tyre_model(choice: TyreChoice, source=None, tyre: MagicFormulaTyre | None = None) -> TyreModel:
    """The model of ``choice``; ``tyre`` (the vehicle's .tir) gives the LuGre lateral stiffness
    (``lugre_lateral = "tir"``; without a tyre the set's own value is used)."""
    if choice.model == "mf":
        return TyreModel()
    if choice.model == "mf_transient":
        return TyreModel("mf_transient", choice.transient.vector(), MFT_N_STATE)
    if choice.model == "dahl":
        return TyreModel("dahl", choice.dahl.vector(), DAHL_N_STATE)
    sets = load_lugre_sets()
    if choice.lugre_set not in sets:
        raise ConfigError(source, "tyre.lugre_set", choice.lugre_set,
                          f"one of {', '.join(sorted(sets))}")
    lugre = sets[choice.lugre_set]
    distributed = choice.model == "lugre_distributed"
    if tyre is not None and choice.lugre_lateral == "tir":
        lugre = lateral_lugre(lugre, tyre, distributed)
    if not distributed:
        return TyreModel("lugre", lugre.vector(), LUGRE_LUMPED_N_STATE)
    return TyreModel("lugre_distributed", lugre.vector(), lugre.distributed_n_state)


def handling_warning(model: str, steers: bool) -> str | None:
    """The warning for a run that steers with a tyre model unfit for handling, else None."""
    if model == "dahl" and steers:
        return ("tyre.model = dahl has no slip stiffness (its steady force is mu Fz at any slip "
                "angle): a steering manoeuvre corners far harder than with mf; use it for "
                "standstill and longitudinal studies, lugre or mf_transient for handling")
    return None
