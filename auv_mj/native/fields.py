"""An ocean current's field in compiled code: its kind's own ``sample_data``, compiled.

A field (:class:`auv_mj.currents.CurrentField`) is its numbers, :attr:`~CurrentField.data`
(a frozen dataclass), and a module-level function of them, :attr:`~CurrentField.sample_data`.
:func:`compile_field` compiles that very function (:func:`auv_mj.native.pure.compilable`)
into a *sampler*: a C function ``void(double *block, double t, double x, double y)`` made
once per (function, view type) and cached on disk like the drivers
(:func:`auv_mj.native.pure.specialise_cfunc`). Each simulation's field lives in a float64
*block* (:class:`FieldBlock`): the sampler's address, the held step start, the eight numbers
of the last sample, then the data's view flattened (arrays by address and shape,
:func:`auv_mj.native.views.flatten`).

Why a function pointer and not a callback per kind: MuJoCo has one ``mjcb_control`` per
process, so the one compiled callback (:mod:`auv_mj.native.hydro`) serves every simulation;
it finds a simulation's block through its context and calls the block's sampler through
the address stored there (:func:`field_sample`), so simulations with different kinds of
current step side by side on threads, each through its own kind's compiled function. The
compiled drivers sample the field the same way for the logged current columns and set the
held step start at every step (what :meth:`CurrentField.hold` does in the Python loop).
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from auv_mj.currents import CurrentField
from auv_mj.native import ffi, pure
from auv_mj.native.compile import as_address, doubles, jit, load_view, view_size
from auv_mj.native.views import flatten, view

SAMPLER, HELD, OUT, VIEW_AT = 0, 1, 2, 10  # the block: address, held t, sample (8), view
SIGNATURE = types.void(types.voidptr, types.float64, types.float64, types.float64)
"""The sampler's C signature: (block, t, x, y); it writes the sample into block[OUT:]."""


@intrinsic
def _call(typingctx, function, block, t, x, y):
    """Call the sampler at the int64 address ``function`` on the block at ``block``."""
    sig = types.void(types.int64, types.int64, types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        double, pointer = ir.DoubleType(), ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [pointer, double, double, double])
        target = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(target, [builder.inttoptr(args[1], pointer), args[2], args[3], args[4]])
        return context.get_dummy_value()

    return sig, codegen


@jit
def field_sample(address, t, x, y):
    """The :data:`auv_mj.currents.Sample` of the field in the block at ``address`` at
    (t, x, y), on the step its block holds."""
    block = doubles(address, VIEW_AT)
    _call(np.int64(block[SAMPLER]), address, float(t), float(x), float(y))
    return (
        block[OUT], block[OUT + 1], block[OUT + 2], block[OUT + 3],
        block[OUT + 4], block[OUT + 5], block[OUT + 6], block[OUT + 7],
    )  # fmt: skip


def sampler(sample_data, view_type, size):
    """The sampler of ``sample_data`` for data of numba type ``view_type`` (a block of
    ``size`` slots): the kind's own function on the view its block holds."""

    def run(pointer, t, x, y):
        block = doubles(as_address(pointer), size)
        data = load_view(block, VIEW_AT, view_type)
        s0, s1, s2, s3, s4, s5, s6, s7 = sample_data(data, block[HELD], t, x, y)
        block[OUT], block[OUT + 1], block[OUT + 2], block[OUT + 3] = s0, s1, s2, s3
        block[OUT + 4], block[OUT + 5], block[OUT + 6], block[OUT + 7] = s4, s5, s6, s7

    return run


def why_not(field) -> str | None:
    """Why ``field`` has no compiled form before compiling anything (None: it may)."""
    cls = type(field)
    name = cls.__name__
    if not isinstance(field, CurrentField):
        return f"the current field {name} is not an auv_mj.currents.CurrentField"
    if cls.hold is not CurrentField.hold:
        return f"the current field {name} overrides CurrentField.hold (no compiled form)"
    if cls.sample_data is CurrentField.sample_data:
        return (
            f"the current field {name} has no sample_data(data, held, t, x, y) function "
            "(docs/currents.md)"
        )
    data = field.data
    if not dataclasses.is_dataclass(data) or isinstance(data, type):
        return f"the current field {name}'s data is not a dataclass instance"
    try:
        method = pure.method(cls, "sample_data")
    except pure.NotCompilable as exc:
        return str(exc)
    if method.takes_self:
        return f"the current field {name}'s sample_data must be a staticmethod of its data"
    return None


class FieldBlock:
    """One simulation's field for compiled code: the float64 block (see the module
    docstring) and what it points into, kept alive together."""

    def __init__(self, field, compiled) -> None:
        self.field = field
        self.data = view(field.data)  # its arrays: the memory the block's addresses name
        flat = flatten(self.data)
        self.array = np.zeros(VIEW_AT + len(flat))
        self.array[SAMPLER] = ffi.exact_address(compiled.address)
        self.array[HELD] = field.held
        self.array[VIEW_AT:] = flat
        self.compiled = compiled
        self.address = ffi.exact_address(self.array.ctypes.data)

    def hold(self, t: float) -> None:
        """The step the Python loop holds (:meth:`auv_mj.currents.CurrentField.hold`)."""
        self.array[HELD] = t


def compile_field(field) -> tuple[FieldBlock | None, str]:
    """(the field's block, "") or (None, why the field has no compiled form, in one line):
    compiles (or loads from the disk cache) its kind's sampler."""
    why = why_not(field)
    if why is not None:
        return None, why
    function = pure.method(type(field), "sample_data").function
    try:
        view_type = numba.typeof(view(field.data))
        size = VIEW_AT + view_size(view_type)
        with ffi.compile_lock():
            compiled = pure.specialise_cfunc(sampler, SIGNATURE, function, view_type, size)
    except Exception as exc:  # numba's errors: the kind is not in the compilable subset
        return None, f"current not compiled: {pure.compile_error(exc)}"
    return FieldBlock(field, compiled), ""


NO_FIELD = np.zeros(VIEW_AT)
"""The block a driver gets for a run without a field (never sampled)."""
NO_FIELD[HELD] = math.nan
