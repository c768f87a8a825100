"""The registry the compiled passive callback finds each plant's arrays in, and the
intrinsics it reads them with (:mod:`vehsim.plant.routing`).

The registry's address reaches the callback at run time, through the linker symbol
:data:`REGISTRY_SYMBOL` (llvmlite's ``add_symbol``), not as a constant compiled into it, so
the callback is cached on disk like every other kernel instead of being compiled (4 s) in
every process.
"""

from __future__ import annotations

import llvmlite.binding as llvm
import numpy as np
from llvmlite import ir

from vehsim.jitcache import numba  # numba, with the kernel cache keyed to this source
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from .kernel import STEP_ARRAYS

MAX_PLANTS = 16
SLOTS = 1 + 3 * len(STEP_ARRAYS)    # MjData address, then (address, rows, cols) per array
REGISTRY = np.zeros((MAX_PLANTS, SLOTS), dtype=np.int64)


@intrinsic
def as_pointer(typingctx, address):
    """int64 address -> void* (to view plant arrays inside the compiled callback)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)
    return types.voidptr(types.int64), codegen


@intrinsic
def as_address(typingctx, pointer):
    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], cgutils.intp_t)
    return types.int64(types.voidptr), codegen


@numba.njit(inline="always")
def vector(r, j, dtype):
    """View of array j of registry row r, 1-D."""
    return numba.carray(as_pointer(r[1 + 3 * j]), (r[2 + 3 * j],), dtype)


@numba.njit(inline="always")
def matrix(r, j, dtype):
    """View of array j of registry row r, 2-D."""
    return numba.carray(as_pointer(r[1 + 3 * j]), (r[2 + 3 * j], r[3 + 3 * j]), dtype)


REGISTRY_SYMBOL = "vehsim_plant_registry"
llvm.add_symbol(REGISTRY_SYMBOL, REGISTRY.ctypes.data)   # before the callback is loaded or compiled


@intrinsic
def registry_address(typingctx):
    """The registry's address, resolved when the compiled callback is linked into the process."""
    def codegen(context, builder, signature, args):
        gv = cgutils.add_global_variable(builder.module, ir.IntType(64), REGISTRY_SYMBOL)   # extern
        return builder.ptrtoint(gv, cgutils.intp_t)
    return types.int64(), codegen
