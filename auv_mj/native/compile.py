"""How auv-mj compiles: one numba decorator, pointer casts, MuJoCo's functions by name.

Every compiled function is ``@jit``: nopython, GIL released, cached on disk next to its
source (or in ``NUMBA_CACHE_DIR``) so only the first run in a fresh installation pays the
compile, and numpy's error model (a division by zero gives inf or nan, as a C loop would,
instead of raising inside a MuJoCo callback). No fastmath: the compiled code evaluates every
expression in the order it is written, as CPython does, which is what lets the compiled path
agree with the Python one to rounding (``tests/test_native.py``).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from auv_mj.native import ffi

ffi.load_library()

jit = numba.njit(cache=True, nogil=True, error_model="numpy")

mj_step = types.ExternalFunction("mj_step", types.void(types.voidptr, types.voidptr))
mj_fwdActuation = types.ExternalFunction(
    "mj_fwdActuation", types.void(types.voidptr, types.voidptr)
)
_vp = types.voidptr
mj_jacBody = types.ExternalFunction("mj_jacBody", types.void(_vp, _vp, _vp, _vp, types.int32))
mj_jacDot = types.ExternalFunction("mj_jacDot", types.void(_vp, _vp, _vp, _vp, _vp, types.int32))
mj_fullM = types.ExternalFunction("mj_fullM", types.void(_vp, _vp, _vp))

_OFFSETS = ffi.offsets()
TIME_OFFSET = _OFFSETS["time"]
BAD_QPOS_OFFSET, BAD_QACC_OFFSET = _OFFSETS["bad_qpos"], _OFFSETS["bad_qacc"]
NNUMERICDATA_OFFSET, NUMERIC_DATA_OFFSET = _OFFSETS["nnumericdata"], _OFFSETS["numeric_data"]


@intrinsic
def as_pointer(typingctx, address):
    """An int64 address as a void pointer (for carray and MuJoCo's functions)."""
    sig = types.voidptr(address)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return sig, codegen


@intrinsic
def as_address(typingctx, pointer):
    """A void pointer as an int64 address."""
    sig = types.int64(pointer)

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], cgutils.intp_t)

    return sig, codegen


@jit
def doubles(address, n):
    """n float64 values at ``address``, as an array view."""
    return numba.carray(as_pointer(address), (n,), np.float64)


@jit
def int64_at(address):
    return numba.carray(as_pointer(address), (1,), np.int64)[0]


@jit
def int32_at(address):
    return numba.carray(as_pointer(address), (1,), np.int32)[0]
