"""Tyre models: TNO .tir reader and the Magic Formula (MF 5.2 / 6.1 / 6.2), MFeval-compatible."""

# The modules load on first use (numba and the kernels with them): ``vehsim.tyre.model_names``
# and the .tir reader are importable without compiling anything.
_CURVES = ("eval_csv", "plot_curves")


def __getattr__(name: str):
    if name.startswith("__"):
        raise AttributeError(name)
    import importlib

    module = importlib.import_module(".curves" if name in _CURVES else ".magic_formula", __name__)
    try:
        value = getattr(module, name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    globals()[name] = value
    return value
