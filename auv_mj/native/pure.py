"""Compiling the pure functions as they are written: one source for both engines.

The Python engine calls a controller's ``step``, a trajectory's ``sample``, eq. (40) and the
hydrodynamics as plain Python. The native engine compiles those same function objects: it
walks each entry point's call graph (the global names and module attributes its code reads,
the cells of its closure) and registers every plain Python function it finds with
``numba.extending.register_jitable``, which leaves the function itself untouched (Python
callers still get the function as written) and lets compiled code call it. Nothing is
rewritten, so there is nothing to hold equal: a compiled function *is* the module's function.

What compiles is the subset numba's nopython mode takes: floats, ints, bools, tuples and
NamedTuples (constructed, unpacked, indexed by constants), ``math``, ``if``/``for``/
``while``, calls of other such functions, ``raise`` with a constant message. Parameters reach
compiled code as :func:`auv_mj.native.views.view` NamedTuples of their dataclasses; a method
gets the view of its instance as ``self``. What does not compile (f-strings, dicts, numpy
object arrays, attributes that are not in the view, a ``self`` that is not a dataclass) makes
:func:`compiles` return the compiler's first line, and the run takes the Python loop with
that reason in its summary.

:func:`specialise` compiles a driver closure per set of components (a controller's step and
log, a trajectory's sample, ...) and caches it on disk under a key made of the components'
identities (module, qualified name, code) and a hash of every source file in the call graph,
so a changed controller recompiles and an unchanged one loads in a fraction of a second.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import re
import threading
import types as pytypes
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, NamedTuple

import numba
from numba.core import sigutils
from numba.core.caching import IndexDataCacheFile
from numba.core.ccallback import CFunc
from numba.extending import overload, register_jitable

from auv_mj.native.compile import OPTIONS, STAMP, TreeCache, c_remainder

_LIBRARY_MODULES = ("numba", "numpy", "math", "builtins", "mujoco", "llvmlite", "typing")
_REGISTERED: dict[Callable, frozenset[str]] = {}  # function -> the source files of its graph
_OWN_OVERLOAD: set[Callable] = set()  # functions whose compiled form is a numba overload
_LOCK = threading.RLock()


@overload(math.remainder)
def _remainder(x, y):  # math.remainder in compiled code: C99's remainder(), as CPython's
    def impl(x, y):
        return c_remainder(x, y)

    return impl


def has_overload(f: pytypes.FunctionType) -> pytypes.FunctionType:
    """Mark ``f`` as compiled through its own ``numba.extending.overload`` (its Python body
    is what Python callers run): :func:`compilable` leaves it alone."""
    _OWN_OVERLOAD.add(f)
    return f


class NotCompilable(Exception):
    """A component has no compiled form; the message says why, in one line."""


def _code_objects(code: pytypes.CodeType) -> Iterable[pytypes.CodeType]:
    yield code
    for const in code.co_consts:
        if isinstance(const, pytypes.CodeType):
            yield from _code_objects(const)


def _is_library(obj: Any) -> bool:
    module = getattr(obj, "__module__", None) or getattr(obj, "__name__", "")
    return module.split(".")[0] in _LIBRARY_MODULES


def _callees(f: pytypes.FunctionType) -> Iterable[pytypes.FunctionType]:
    """The plain Python functions ``f``'s code can call: its global names, the attributes of
    the modules it names, its closure's cells."""
    names = {n for code in _code_objects(f.__code__) for n in code.co_names}
    for name in names:
        obj = f.__globals__.get(name)
        if isinstance(obj, pytypes.FunctionType):
            yield obj
        elif isinstance(obj, pytypes.ModuleType) and not _is_library(obj):
            for attr in names:
                member = getattr(obj, attr, None)
                if isinstance(member, pytypes.FunctionType):
                    yield member
    for cell in f.__closure__ or ():
        try:
            value = cell.cell_contents
        except ValueError:  # an empty cell
            continue
        if isinstance(value, pytypes.FunctionType):
            yield value


def _source_file(f: pytypes.FunctionType) -> str | None:
    try:
        path = inspect.getsourcefile(f)
    except TypeError:
        return None
    return path if path and Path(path).is_file() else None


def compilable(f: pytypes.FunctionType) -> frozenset[str]:
    """Make ``f`` and every plain function it can call callable from compiled code; returns
    the source files of that call graph (what the disk cache is keyed by)."""
    with _LOCK:
        files: set[str] = set()
        pending, seen = [f], set()
        while pending:
            g = pending.pop()
            if g in seen or _is_library(g) or g in _OWN_OVERLOAD:
                continue
            seen.add(g)
            if g in _REGISTERED:
                files |= _REGISTERED[g]
                continue
            register_jitable(error_model="numpy")(g)
            source = _source_file(g)
            if source is not None:
                files.add(source)
            pending.extend(_callees(g))
        result = frozenset(files)
        _REGISTERED[f] = result
        return result


class Method(NamedTuple):
    """A component's method as compiled code calls it: the function and whether it takes
    the instance (as its view) first."""

    function: pytypes.FunctionType
    takes_self: bool


def method(cls: type, name: str) -> Method:
    """``cls.name`` as a :class:`Method`, or :class:`NotCompilable`."""
    attr = inspect.getattr_static(cls, name, None)
    if isinstance(attr, staticmethod):
        attr = attr.__func__
        takes_self = False
    else:
        takes_self = True
    if not isinstance(attr, pytypes.FunctionType):
        raise NotCompilable(f"{cls.__name__}.{name} is not a plain Python function")
    return Method(attr, takes_self)


def bind(m: Method, arity: int) -> pytypes.FunctionType:
    """A function of (instance, ``arity`` arguments) calling ``m`` with or without the
    instance: one calling convention for the compiled driver."""
    f = m.function
    if arity == 1:
        if m.takes_self:

            def call(obj, a):
                return f(obj, a)
        else:

            def call(obj, a):
                return f(a)
    elif arity == 3:
        if m.takes_self:

            def call(obj, a, b, c):
                return f(obj, a, b, c)
        else:

            def call(obj, a, b, c):
                return f(a, b, c)
    elif arity == 5:
        if m.takes_self:

            def call(obj, a, b, c, d, e):
                return f(obj, a, b, c, d, e)
        else:

            def call(obj, a, b, c, d, e):
                return f(a, b, c, d, e)
    else:
        raise ValueError(f"no calling convention for {arity} arguments")
    compilable(call)
    return call


def identity(obj: Any) -> str:
    """A text that names ``obj`` the same way in every process: functions by module,
    qualified name, code and closure; constants by value."""
    if isinstance(obj, pytypes.FunctionType):
        code = hashlib.sha256(obj.__code__.co_code).hexdigest()[:16]
        cells = ",".join(identity(c.cell_contents) for c in obj.__closure__ or ())
        return f"{obj.__module__}.{obj.__qualname__}[{code}]({cells})"
    if isinstance(obj, type):
        return f"{obj.__module__}.{obj.__qualname__}"
    if isinstance(obj, numba.types.Type):  # e.g. a view's type: its name says its fields
        return f"numba:{obj}"
    if obj is None or isinstance(obj, bool | int | float | str):
        return repr(obj)
    if isinstance(obj, tuple):
        return "(" + ",".join(identity(x) for x in obj) + ")"
    raise TypeError(f"no stable identity for {type(obj).__name__}")


def source_stamp(files: Iterable[str]) -> str:
    """A cache stamp of the native package (:data:`auv_mj.native.compile.STAMP`) and the
    contents of ``files``."""
    h = hashlib.sha256(STAMP.encode())
    for path in sorted(files):
        h.update(path.encode() + b"\0" + Path(path).read_bytes() + b"\0")
    return h.hexdigest()


class _TolerantIndex(IndexDataCacheFile):
    """numba's cache index, read as empty when it cannot be unpickled (it names classes a
    process has not made yet), so the function compiles and the index is written anew."""

    def _load_index(self):
        try:
            return super()._load_index()
        except Exception:
            return {}


class ClosureCache(TreeCache):
    """:class:`TreeCache` for a driver closure: indexed by its cells' :func:`identity`
    (numba's own key pickles them, and a dispatcher pickles with a fresh id in every
    process) and the signature's text (its view classes are made at run time)."""

    def __init__(self, py_func):
        super().__init__(py_func)
        self._cache_file = _TolerantIndex(
            cache_path=self._cache_file._cache_path,
            filename_base=self._impl.filename_base,
            source_stamp=self._cache_file._source_stamp,
        )

    def _index_key(self, sig, codegen):
        code = hashlib.sha256(self._py_func.__code__.co_code).hexdigest()
        cells = identity(tuple(c.cell_contents for c in self._py_func.__closure__ or ()))
        return (str(sig), codegen.magic_tuple(), (code, hashlib.sha256(cells.encode()).hexdigest()))


_SPECIALISED: dict[str, Any] = {}


def _specialised(key: str, factory, components, build):
    """The compiled ``factory(*components)`` under ``key``, made once in a process by
    ``build(function, cache)`` with the disk cache of its identities and sources."""
    with _LOCK:
        compiled = _SPECIALISED.get(key)
        if compiled is None:
            function = factory(*components)
            files = set(compilable(function))
            stamp = source_stamp(files | {inspect.getsourcefile(factory)})
            cache = type("ClosureCache", (ClosureCache,), {"stamp": stamp})(function)
            compiled = _SPECIALISED[key] = build(function, cache)
        return compiled


def specialise(factory: Callable[..., pytypes.FunctionType], *components: Any):
    """The compiled driver ``factory(*components)``, one per set of components in a process,
    cached on disk under their identities and the sources they reach."""

    def build(driver, cache):
        compiled = numba.njit(**OPTIONS)(driver)
        compiled._cache = cache
        return compiled

    return _specialised(identity((factory, *components)), factory, components, build)


def specialise_cfunc(factory: Callable[..., pytypes.FunctionType], signature, *components: Any):
    """:func:`specialise` for a C function: ``factory(*components)`` compiled at once as a
    ``numba.cfunc`` of ``signature`` (its ``address`` is a C function pointer)."""

    def build(function, cache):
        compiled = CFunc(function, sigutils.normalize_signature(signature), locals={},
                         options=dict(OPTIONS))  # fmt: skip
        compiled._cache = cache
        compiled.compile()
        return compiled

    key = identity((factory, *components)) + f"|{signature}"
    return _specialised(key, factory, components, build)


_NOISE = (
    "During:", "There are", "- Of which", "Overload ", "With argument", "Rejected as",
    "raised from", ">>>", "<source elided>", "No implementation of function",
)


def _plain(line: str) -> str:
    while "\x1b[" in line:  # numba colours its messages with ANSI escapes
        start = line.index("\x1b[")
        end = line.find("m", start)
        line = line[:start] + line[end + 1 :] if end != -1 else line[:start]
    return line.strip()


def _short_types(line: str, limit: int = 160) -> str:
    """``line`` with numba's long type descriptions, ``CTParamsView_...(float64, ...)``,
    cut to their names when the line is longer than ``limit``."""
    if len(line) <= limit:
        return line
    previous = None
    while previous != line:  # innermost groups first
        previous, line = line, re.sub(r"\([^()]*\)", "\x00", line)
    return line.replace("\x00", "(...)")


def compile_error(exc: BaseException) -> str:
    """What a numba compile error says, in one line: its innermost message and where (the
    first message that is not numba's own framing, and the source line it points at)."""
    lines = [_plain(line) for line in str(exc).splitlines()]
    in_source = False
    for i, line in enumerate(lines):
        if line.startswith("File "):
            in_source = True
            continue
        if in_source:
            in_source = line.strip("^ ") != ""
            continue
        if not line or line.startswith(_NOISE) or "Failed in nopython mode" in line:
            continue
        where = next((x.rstrip(":") for x in lines[i + 1 :] if x.startswith("File ")), "")
        where = where.replace('File "', "").replace('", line ', ":")
        line = _short_types(line)
        return f"{line} ({where})" if where else line
    return f"{type(exc).__name__}: {lines[0] if lines else ''}"
