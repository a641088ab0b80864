"""How auv-mj compiles: one numba decorator, pointer casts, MuJoCo's functions by name.

Every compiled function is ``@jit``: nopython, GIL released, cached on disk next to its
source (or in ``NUMBA_CACHE_DIR``) so only the first run in a fresh installation pays the
compile, and numpy's error model (a division by zero gives inf or nan, as a C loop would,
instead of raising inside a MuJoCo callback). No fastmath: the compiled code evaluates every
expression in the order it is written, as CPython does, which is what lets the compiled path
write the same bytes as the Python one (``tests/test_native.py``).

The disk cache is stamped with more than one file (:func:`tree_stamp`). numba's own stamp is
the hash of the function's own source file only and it tracks no callee, so a change to
``hydro.py`` alone would leave the compiled callback of ``native/hydro.py`` with the old
forces compiled in, loaded from the cache without a word. Here every cache index also carries
a hash of every ``auv_mj/native/*.py``, MuJoCo's version and the struct offsets the code has
baked in as constants (:mod:`auv_mj.native.ffi`), and the callers that compile the pure
modules add every source file their call graphs reach (:func:`auv_mj.native.pure.source_stamp`),
so any change to any of them recompiles what it touches on the next import (:class:`TreeCache`;
the stale index is overwritten in place, so the cache does not grow).

Also here: :func:`load_view`, which reads a parameter view back from a context array.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable
from pathlib import Path

import mujoco
import numba
import numpy as np
from numba import types
from numba.core import cgutils, sigutils
from numba.core.caching import FunctionCache, IndexDataCacheFile
from numba.core.ccallback import CFunc
from numba.extending import intrinsic
from numba.np.arrayobj import populate_array

from auv_mj.native import ffi

ffi.load_library()

NATIVE = Path(__file__).resolve().parent
"""The package whose sources stamp the cache (``auv_mj/native``)."""
OPTIONS = {"nogil": True, "error_model": "numpy"}
"""How everything compiles: nopython, the GIL released, numpy's error model."""


def tree_stamp(folder: Path, extra: Iterable[object] = ()) -> str:
    """A hash of every ``*.py`` in ``folder`` (names and contents, in name order) and of the
    ``repr`` of each of ``extra``."""
    h = hashlib.sha256()
    for path in sorted(Path(folder).glob("*.py")):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    for item in extra:
        h.update(repr(item).encode() + b"\0")
    return h.hexdigest()


class TreeCache(FunctionCache):
    """numba's per-function disk cache with the index stamped by (the function's own file,
    :attr:`stamp`): an index written under another stamp reads as empty, and the function
    compiles again and overwrites it. Subclassed per stamp by :func:`cached_jit`."""

    stamp = ""

    def __init__(self, py_func):
        super().__init__(py_func)
        own = self._impl.locator.get_source_stamp()
        self._cache_file = IndexDataCacheFile(
            cache_path=self._cache_path,
            filename_base=self._impl.filename_base,
            source_stamp=(own, self.stamp),
        )


def cached_jit(stamp: str) -> tuple[Callable, Callable]:
    """(jit, cfunc): decorators compiling with :data:`OPTIONS` and caching under ``stamp``
    (:class:`TreeCache`); ``cfunc(sig)(f)`` compiles ``f`` at once, as ``numba.cfunc`` does."""
    cache = type("TreeCache", (TreeCache,), {"stamp": stamp})

    def jit(f):
        dispatcher = numba.njit(**OPTIONS)(f)
        dispatcher._cache = cache(f)  # what enable_caching() sets, with the tree's stamp
        return dispatcher

    def cfunc(sig):
        def wrap(f):
            signature = sigutils.normalize_signature(sig)
            compiled = CFunc(f, signature, locals={}, options=dict(OPTIONS))
            compiled._cache = cache(f)
            compiled.compile()
            return compiled

        return wrap

    return jit, cfunc


STAMP = tree_stamp(NATIVE, (mujoco.__version__, sorted(ffi.offsets().items())))
"""This package's cache stamp: its sources, MuJoCo's version, the struct offsets."""
jit, cfunc = cached_jit(STAMP)

mj_step = types.ExternalFunction("mj_step", types.void(types.voidptr, types.voidptr))
mj_fwdActuation = types.ExternalFunction(
    "mj_fwdActuation", types.void(types.voidptr, types.voidptr)
)
_vp = types.voidptr
mj_jacBody = types.ExternalFunction("mj_jacBody", types.void(_vp, _vp, _vp, _vp, types.int32))
mj_jacDot = types.ExternalFunction("mj_jacDot", types.void(_vp, _vp, _vp, _vp, _vp, types.int32))
mj_fullM = types.ExternalFunction("mj_fullM", types.void(_vp, _vp, _vp))
mju_quat2Mat = types.ExternalFunction("mju_quat2Mat", types.void(_vp, _vp))
mju_normalize4 = types.ExternalFunction("mju_normalize4", types.float64(_vp))
# C99's remainder() is the exact IEEE remainder, as Python's math.remainder
c_remainder = types.ExternalFunction("remainder", types.float64(types.float64, types.float64))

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


def _scalars(ty) -> list:
    if isinstance(ty, types.BaseTuple):
        return [leaf for item in ty.types for leaf in _scalars(item)]
    if isinstance(ty, types.Array):  # its address, then its shape
        return [types.int64] * (1 + ty.ndim)
    return [ty]


def view_size(ty) -> int:
    """How many float64 slots :func:`load_view` reads for the view type ``ty``."""
    return len(_scalars(ty))


@intrinsic
def load_view(typingctx, array, start, view_type):
    """The view (a NamedTuple, :mod:`auv_mj.native.views`) of numba type ``view_type`` (a
    compile-time constant) from ``array[start:]``, where :func:`views.flatten` put its
    numbers: each scalar converted back to its own type (float, int, bool), each C-contiguous
    array made from its address and shape (no copy: the array the view was made of)."""
    target = view_type.instance_type if isinstance(view_type, types.TypeRef) else view_type

    def codegen(context, builder, signature, args):
        array_type = signature.args[0]
        values = context.make_array(array_type)(context, builder, args[0])
        base = context.cast(builder, args[1], signature.args[1], types.intp)
        count = [0]

        def slot(ty):
            index = builder.add(base, context.get_constant(types.intp, count[0]))
            count[0] += 1
            pointer = cgutils.get_item_pointer(context, builder, array_type, values, [index])
            return context.cast(builder, builder.load(pointer), types.float64, ty)

        def assemble(ty):
            if isinstance(ty, types.BaseTuple):
                return context.make_tuple(builder, ty, [assemble(item) for item in ty.types])
            if isinstance(ty, types.Array):
                return _array_at(context, builder, ty, slot(types.intp),
                                 [slot(types.intp) for _ in range(ty.ndim)])  # fmt: skip
            return slot(ty)

        return assemble(target)

    return target(array, start, view_type), codegen


def _array_at(context, builder, ty, address, shape):
    """The C-contiguous array of type ``ty`` over the memory at ``address`` with ``shape``
    (no owner: whoever made the address keeps the memory alive)."""
    array = context.make_array(ty)(context, builder)
    itemsize = context.get_abi_sizeof(context.get_data_type(ty.dtype))
    strides, step = [], context.get_constant(types.intp, itemsize)
    for n in reversed(shape):
        strides.insert(0, step)
        step = builder.mul(step, n)
    populate_array(
        array, data=builder.inttoptr(address, array.data.type), shape=shape, strides=strides,
        itemsize=context.get_constant(types.intp, itemsize), meminfo=None,
    )  # fmt: skip
    return array._getvalue()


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
