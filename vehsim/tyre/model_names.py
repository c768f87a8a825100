"""The tyre models a scenario may choose (``[tyre] model``) and what each is for, apart from
:mod:`vehsim.tyre.models` so that ``vehsim list`` names them without compiling anything."""

TYRE_MODELS = ("mf", "mf_transient", "dahl", "lugre", "lugre_distributed")
TYRE_MODEL_USE = {   # what each is for (``vehsim list``)
    "mf": "steady Magic Formula of the .tir: handling and longitudinal (no static friction)",
    "mf_transient": "MF with relaxation lengths: handling, low speed and standstill",
    "dahl": "Dahl friction: standstill and longitudinal studies only (no slip stiffness; "
            "warns when a run steers)",
    "lugre": "lumped LuGre: longitudinal curve from lugre_set, cornering stiffness from the .tir",
    "lugre_distributed": "distributed LuGre: as lugre, contact patch in cells",
}
