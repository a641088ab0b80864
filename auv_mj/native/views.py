"""Parameter views: what compiled code reads in place of a frozen dataclass.

numba cannot take a dataclass, but it takes a NamedTuple, and a pure function that reads
``params.K1`` or ``params.vehicle.m11`` reads a NamedTuple the same way. :func:`view` makes
that NamedTuple from an instance: its dataclass fields in declaration order, then its public
properties (``m11``, ``added_mass``, ...: derived values the pure code reads as attributes),
each converted to what numba types (floats, ints, bools, None, tuples of numbers, a field's
own C-contiguous float64 numpy array, and nested dataclasses as nested views; a property's
array is left out, since nothing keeps it alive). A value of another
kind (a string, an object) is left out; a compiled function that reads it fails to compile,
and the run takes the Python loop with that reason. A ``float`` field given an integer is
viewed as a float, as the Python code would promote it at its first arithmetic.

The view's class is made once per dataclass and set of names, named after the dataclass and
kept in this module, so it pickles by reference (numba's disk cache stores the types of a
compiled function's arguments).
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
from collections import namedtuple
from functools import cached_property
from typing import Any

import numpy as np

from auv_mj.native.ffi import exact_address

_SKIP = object()
_CLASSES: dict[tuple[type, tuple[str, ...]], type] = {}


def _number(value: Any) -> Any:
    if isinstance(value, bool):
        return value
    if isinstance(value, int | float):
        return value
    return _SKIP


def _convert(value: Any, as_float: bool = False, arrays: bool = False) -> Any:
    """``value`` as numba types it, or :data:`_SKIP` (a float64 array only if ``arrays``:
    a dataclass field's own, C-contiguous)."""
    if value is None:
        return None
    number = _number(value)
    if number is not _SKIP:
        if as_float and not isinstance(number, bool):
            return float(number)
        return number
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return view(value)
    if arrays and isinstance(value, np.ndarray) and value.dtype == np.float64:
        if value.flags.c_contiguous:
            return value  # the dataclass's own array: compiled code reads it in place
    if isinstance(value, tuple) and hasattr(value, "_fields"):  # a NamedTuple: as it is
        return value
    if isinstance(value, tuple):
        items = tuple(_convert(v) for v in value)
        if any(v is _SKIP for v in items):
            return _SKIP
        if items and all(isinstance(v, float | int) and not isinstance(v, bool) for v in items):
            return tuple(float(v) for v in items)  # one element type: a numba UniTuple
        return items
    return _SKIP


def _properties(cls: type) -> list[str]:
    names = set()
    for base in cls.__mro__:
        for name, attr in vars(base).items():
            if not name.startswith("_") and isinstance(attr, property | cached_property):
                names.add(name)
    return sorted(names)


def _is_float(field: dataclasses.Field) -> bool:
    return field.type in (float, "float")


def view(obj: Any) -> Any:
    """The NamedTuple view of the dataclass instance ``obj`` (see the module docstring)."""
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        raise TypeError(f"a view is made of a dataclass instance, not {type(obj).__name__}")
    values: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = _convert(getattr(obj, f.name), _is_float(f), arrays=True)
        if value is not _SKIP:
            values[f.name] = value
    for name in _properties(type(obj)):
        if name in values:
            continue
        try:
            value = _convert(getattr(obj, name))
        except Exception:  # a property that cannot be evaluated is not part of the view
            continue
        if value is not _SKIP:
            values[name] = value
    return view_class(type(obj), tuple(values))(*values.values())


def view_class(cls: type, names: tuple[str, ...]) -> type:
    """The NamedTuple class with fields ``names`` viewing the dataclass ``cls`` (one per
    dataclass and set of names, kept in this module under a stable name)."""
    key = (cls, names)
    made = _CLASSES.get(key)
    if made is None:
        digest = hashlib.sha256(
            f"{cls.__module__}.{cls.__qualname__}:{','.join(names)}".encode()
        ).hexdigest()[:12]
        name = f"{cls.__qualname__.replace('.', '_')}View_{digest}"
        made = namedtuple(name, names, module=__name__)
        setattr(sys.modules[__name__], name, made)
        _CLASSES[key] = made
    return made


def flatten(value: Any) -> list[float]:
    """A view's numbers in field order, nested tuples depth first, as floats (bools as 0/1):
    what a context array holds for :func:`auv_mj.native.compile.load_view` to read back. An
    array is its data's address (exact as a float, :func:`auv_mj.native.ffi.exact_address`)
    and its shape: the caller keeps the array alive while compiled code reads the view."""
    if isinstance(value, tuple):
        out: list[float] = []
        for item in value:
            out += flatten(item)
        return out
    if isinstance(value, bool | int | float):
        return [float(value)]
    if isinstance(value, np.ndarray) and value.dtype == np.float64 and value.flags.c_contiguous:
        return [exact_address(value.ctypes.data), *(float(n) for n in value.shape)]
    raise TypeError(f"a view in a context array holds numbers only, not {type(value).__name__}")
