"""The process-global MuJoCo control callback, shared safely between simulations.

MuJoCo keeps one ``mjcb_control`` pointer per process for every model and data. auv-mj
installs a single dispatcher there that looks up the handler registered for the ``MjData``
being stepped, so two simulations in one process never see each other's forces and any
other ``MjData`` steps as if nothing were installed.

The common case, one simulation, skips the dispatcher: a handler registered with
``guarded=True`` promises to return at once, touching nothing, when called with any
``MjData`` but its own (its first statement is ``if d is not data: return``). While it is
the only handler registered it is installed as the callback itself, which saves a Python
call and a dictionary look-up at every evaluation (four per RK4 step); as soon as a second
simulation registers, the dispatcher takes over again.

A compiled (native) handler is registered with its C function pointer
(:func:`register_native`): while every registered handler is native, that pointer itself is
MuJoCo's callback, so stepping never enters Python (the compiled callback finds its own
simulation through the ``mjData``, see :mod:`auv_mj.native.hydro`); next to a Python handler
the dispatcher calls it through ctypes, slower but still correct.

The callback is installed while at least one handler is registered and removed when the
last one leaves (:func:`register` / :func:`unregister`, or the :func:`registered` context
manager, which also removes it when the body raises). While any Python callback is
installed MuJoCo cannot compile models ("Python exception raised"), so compile inside
:func:`suspended`.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import mujoco

Handler = Callable[[mujoco.MjModel, mujoco.MjData], None]

_handlers: dict[int, Handler] = {}
_guarded: set[int] = set()  # ids of data whose handler checks the MjData itself
_native: dict[int, object] = {}  # ids of data whose handler is compiled -> its C pointer
_installed: Handler | None = None  # what auv-mj last installed (dispatcher or a handler)
_lock = threading.RLock()  # registrations from several threads (threaded sweeps)


def _locked(fn):
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with _lock:
            return fn(*args, **kwargs)

    return wrapper


class CallbackError(RuntimeError):
    """A MuJoCo callback failed, or callbacks could not be installed safely."""


def _dispatch(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    # The bindings pass the caller's own MjData object, so id() identifies the simulation.
    # Registered handlers keep their MjData alive, so an id is never reused while registered.
    handler = _handlers.get(id(d))
    if handler is not None:
        handler(m, d)


def _wanted() -> Handler | None:
    """The callback the current registrations need: None, one guarded handler, or the
    dispatcher."""
    if not _handlers:
        return None
    pointers = set(map(id, _native.values()))
    if len(_native) == len(_handlers) and len(pointers) == 1:
        return next(iter(_native.values()))  # type: ignore[return-value]
    if len(_handlers) == 1:
        ((key, handler),) = _handlers.items()
        if key in _guarded:
            return handler
    return _dispatch


def _ours(current: object) -> bool:
    return current is not None and (
        current is _installed or current is _dispatch or any(current is p for p in _native.values())
    )


def _foreign_error(current: object) -> CallbackError:
    return CallbackError(
        f"another mjcb_control callback ({current!r}) is installed; auv-mj will not "
        "replace it. Remove it with mujoco.set_mjcb_control(None) first."
    )


def _sync() -> None:
    """Make MuJoCo's callback what the registrations need, unless someone else's is there."""
    global _installed
    current = mujoco.get_mjcb_control()
    if current is not None and not _ours(current):
        raise _foreign_error(current)
    want = _wanted()
    if current is not want:
        mujoco.set_mjcb_control(want)
    _installed = want


def installed() -> bool:
    """True when auv-mj's callback (dispatcher or a single handler) is MuJoCo's current one."""
    return _ours(mujoco.get_mjcb_control())


@_locked
def ensure_installed() -> None:
    """Install auv-mj's callback if handlers are registered and it is missing (cheap check)."""
    if _handlers and mujoco.get_mjcb_control() is not _installed:
        _sync()


@_locked
def register(data: mujoco.MjData, handler: Handler, *, guarded: bool = False) -> None:
    """Route callbacks for ``data`` to ``handler``; installs the callback if needed.

    ``guarded=True``: ``handler`` itself returns without effect for any other ``MjData``,
    so it may be installed directly while it is the only one (see the module docstring).
    Raises :class:`CallbackError`, registering nothing, if a foreign callback is installed.
    """
    current = mujoco.get_mjcb_control()
    if current is not None and not _ours(current):
        raise _foreign_error(current)
    key = id(data)
    _handlers[key] = handler
    _native.pop(key, None)
    if guarded:
        _guarded.add(key)
    else:
        _guarded.discard(key)
    _sync()


@_locked
def register_native(data: mujoco.MjData, pointer) -> None:
    """Route callbacks for ``data`` to the compiled handler ``pointer`` (a ctypes function
    pointer ``void(const mjModel*, mjData*)`` that returns at once for any other data).
    Raises :class:`CallbackError`, registering nothing, if a foreign callback is installed.
    """
    current = mujoco.get_mjcb_control()
    if current is not None and not _ours(current):
        raise _foreign_error(current)

    def through_ctypes(m: mujoco.MjModel, d: mujoco.MjData) -> None:
        pointer(m._address, d._address)  # next to Python handlers, from the dispatcher

    key = id(data)
    _handlers[key] = through_ctypes
    _guarded.discard(key)
    _native[key] = pointer
    _sync()


@_locked
def unregister(data: mujoco.MjData) -> None:
    """Stop routing ``data``; removes the callback when no handler is left. Idempotent.

    Never raises: a foreign callback installed meanwhile is left in place.
    """
    global _installed
    key = id(data)
    _handlers.pop(key, None)
    _guarded.discard(key)
    was_native = _native.pop(key, None)
    if was_native is not None and mujoco.get_mjcb_control() is was_native:
        _sync()
    elif _ours(mujoco.get_mjcb_control()):
        _sync()
    elif not _handlers:
        _installed = None


def is_registered(data: mujoco.MjData) -> bool:
    return id(data) in _handlers


@contextmanager
def registered(data: mujoco.MjData, handler: Handler, *, guarded: bool = False) -> Iterator[None]:
    """Register ``handler`` for the duration of the block, removing it even on error."""
    register(data, handler, guarded=guarded)
    try:
        yield
    finally:
        unregister(data)


@contextmanager
def suspended() -> Iterator[None]:
    """Remove whatever Python control callback is installed for the block (to compile a
    model), then put it back (auv-mj's own only if handlers are still registered). A compiled
    callback does not stop MuJoCo compiling and stays: threads stepping compiled simulations
    are never left without their forces. Registrations wait while the block runs."""
    with _lock:
        previous = mujoco.get_mjcb_control()
        if previous is None or any(previous is p for p in _native.values()):
            yield
            return
        mujoco.set_mjcb_control(None)
        try:
            yield
        finally:
            if _ours(previous):
                _sync()
            else:
                mujoco.set_mjcb_control(previous)
