"""Callback routing: MuJoCo's passive-force callback, process-global, to the right plant.

While plants are attached the callback is a numba cfunc (no Python per step) that looks up
the plant of the MjData it is called with in a registry of array addresses and runs
:func:`~vehsim.plant.kernel.step_kernel` on that plant's arrays. If another callback was
installed before, the plants use a Python dispatcher instead, which chains to it for other
MjData. Either way the previous callback comes back when the last plant detaches.
"""

from __future__ import annotations

import contextlib
import os
from typing import TYPE_CHECKING

import mujoco
import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from .kernel import STEP_ARRAYS, step_kernel
from .layout import I_CLOCK

if TYPE_CHECKING:
    from .plant import Plant

_MAX_PLANTS = 16
_SLOTS = 1 + 3 * len(STEP_ARRAYS)    # MjData address, then (address, rows, cols) per array
_REGISTRY = np.zeros((_MAX_PLANTS, _SLOTS), dtype=np.int64)
_ROUTES: dict[int, "Plant"] = {}     # id(MjData) -> the plant that owns it
_previous_callback = None            # whatever was installed before the first plant attached
_compiled_callback = None


@intrinsic
def _as_pointer(typingctx, address):
    """int64 address -> void* (to view plant arrays inside the compiled callback)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)
    return types.voidptr(types.int64), codegen


@intrinsic
def _as_address(typingctx, pointer):
    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], cgutils.intp_t)
    return types.int64(types.voidptr), codegen


@numba.njit(inline="always")
def _vector(r, j, dtype):
    """View of array j of registry row r, 1-D."""
    return numba.carray(_as_pointer(r[1 + 3 * j]), (r[2 + 3 * j],), dtype)


@numba.njit(inline="always")
def _matrix(r, j, dtype):
    """View of array j of registry row r, 2-D."""
    return numba.carray(_as_pointer(r[1 + 3 * j]), (r[2 + 3 * j], r[3 + 3 * j]), dtype)


# The callback's body is generated from STEP_ARRAYS: numba compiles a call only with a fixed
# argument list whose types it knows, and cannot unpack a run-time tuple of arrays of mixed
# rank and dtype, so each view needs its own line with a constant index. Generating those
# few lines keeps the table the one description of the step kernel's arguments.
_CALLBACK_SOURCE = """
def passive(model_pointer, data_pointer):
    reg = numba.carray(_as_pointer(registry_address), (_MAX_PLANTS, _SLOTS), np.int64)
    address = _as_address(data_pointer)
    for p in range(_MAX_PLANTS):
        r = reg[p]
        if r[0] != address:
            continue
{views}
        step_kernel(sensordata[idx[I_CLOCK]], {names})
        return
"""


def callback_source() -> str:
    """Python source of the compiled passive callback (one array view per STEP_ARRAYS row)."""
    views = "\n".join(f"        {name} = {'_matrix' if ndim == 2 else '_vector'}(r, {j}, np.{np.dtype(dtype).name})"
                      for j, (name, ndim, dtype, _) in enumerate(STEP_ARRAYS))
    return _CALLBACK_SOURCE.format(views=views, names=", ".join(a[0] for a in STEP_ARRAYS))


def _make_compiled_callback():
    namespace = {"numba": numba, "np": np, "_as_pointer": _as_pointer, "_as_address": _as_address,
                 "_vector": _vector, "_matrix": _matrix, "step_kernel": step_kernel, "I_CLOCK": I_CLOCK,
                 "_MAX_PLANTS": _MAX_PLANTS, "_SLOTS": _SLOTS,
                 "registry_address": _REGISTRY.ctypes.data}  # fixed for the process: baked in
    exec(compile(callback_source(), "<vehsim.plant passive callback>", "exec"), namespace)
    return numba.cfunc(types.void(types.voidptr, types.voidptr))(namespace["passive"])


def publish(plant: "Plant") -> None:
    """Write the plant's array addresses into its registry row (again after the recording
    array changes)."""
    row = _REGISTRY[plant._slot]
    row[0] = plant.data._address
    for j, (a, (name, ndim, dtype, _)) in enumerate(zip(plant._args, STEP_ARRAYS)):
        assert a.flags.c_contiguous and a.ndim == ndim and a.dtype == dtype, name
        row[1 + 3 * j] = a.ctypes.data
        row[2 + 3 * j] = a.shape[0]
        row[3 + 3 * j] = a.shape[1] if a.ndim == 2 else 0


def _dispatch(model, data):
    plant = _ROUTES.get(id(data))
    if plant is not None:
        plant._passive()
    elif _previous_callback is not None:
        _previous_callback(model, data)


def _install() -> None:
    global _compiled_callback
    if _previous_callback is not None or os.environ.get("VEHSIM_PYTHON_CALLBACK"):
        mujoco.set_mjcb_passive(_dispatch)
        return
    if _compiled_callback is None:
        _compiled_callback = _make_compiled_callback()
    mujoco.set_mjcb_passive(_compiled_callback.ctypes)


@contextlib.contextmanager
def attached(plant: "Plant"):
    """Route MuJoCo's passive callback to ``plant`` while the block runs, then restore it."""
    global _previous_callback
    if not _ROUTES:
        _previous_callback = mujoco.get_mjcb_passive()
    free = [i for i in range(_MAX_PLANTS) if _REGISTRY[i, 0] == 0]
    if not free:
        raise RuntimeError(f"more than {_MAX_PLANTS} plants attached at once")
    plant._slot = free[0]
    publish(plant)
    _ROUTES[id(plant.data)] = plant
    _install()
    try:
        yield plant
    finally:
        del _ROUTES[id(plant.data)]
        _REGISTRY[plant._slot] = 0
        if not _ROUTES:
            mujoco.set_mjcb_passive(_previous_callback)
            _previous_callback = None
