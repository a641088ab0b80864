"""The process-global MuJoCo control callback, shared safely between simulations.

MuJoCo keeps one ``mjcb_control`` pointer per process for every model and data. auv-mj
installs a single dispatcher there that looks up the handler registered for the ``MjData``
being stepped, so two simulations in one process never see each other's forces and any
other ``MjData`` steps as if nothing were installed.

The dispatcher is installed while at least one handler is registered and removed when the
last one leaves (:func:`register` / :func:`unregister`, or the :func:`registered` context
manager, which also removes it when the body raises). While any Python callback is
installed MuJoCo cannot compile models ("Python exception raised"), so compile inside
:func:`suspended`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

import mujoco

Handler = Callable[[mujoco.MjModel, mujoco.MjData], None]

_handlers: dict[int, Handler] = {}


class CallbackError(RuntimeError):
    """A MuJoCo callback failed, or callbacks could not be installed safely."""


def _dispatch(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    # The bindings pass the caller's own MjData object, so id() identifies the simulation.
    # Registered handlers keep their MjData alive, so an id is never reused while registered.
    handler = _handlers.get(id(d))
    if handler is not None:
        handler(m, d)


def installed() -> bool:
    """True when auv-mj's dispatcher is MuJoCo's current control callback."""
    return mujoco.get_mjcb_control() is _dispatch


def _install() -> None:
    current = mujoco.get_mjcb_control()
    if current is None:
        mujoco.set_mjcb_control(_dispatch)
    elif current is not _dispatch:
        raise CallbackError(
            f"another mjcb_control callback ({current!r}) is installed; auv-mj will not "
            "replace it. Remove it with mujoco.set_mjcb_control(None) first."
        )


def _uninstall() -> None:
    if mujoco.get_mjcb_control() is _dispatch:
        mujoco.set_mjcb_control(None)


def ensure_installed() -> None:
    """Install the dispatcher if handlers are registered and it is missing (cheap check)."""
    if _handlers and mujoco.get_mjcb_control() is not _dispatch:
        _install()


def register(data: mujoco.MjData, handler: Handler) -> None:
    """Route callbacks for ``data`` to ``handler``; installs the dispatcher if needed."""
    _install()
    _handlers[id(data)] = handler


def unregister(data: mujoco.MjData) -> None:
    """Stop routing ``data``; removes the dispatcher when no handler is left. Idempotent."""
    _handlers.pop(id(data), None)
    if not _handlers:
        _uninstall()


def is_registered(data: mujoco.MjData) -> bool:
    return id(data) in _handlers


@contextmanager
def registered(data: mujoco.MjData, handler: Handler) -> Iterator[None]:
    """Register ``handler`` for the duration of the block, removing it even on error."""
    register(data, handler)
    try:
        yield
    finally:
        unregister(data)


@contextmanager
def suspended() -> Iterator[None]:
    """Remove whatever control callback is installed for the block (to compile a model),
    then put it back (auv-mj's dispatcher only if handlers are still registered)."""
    previous = mujoco.get_mjcb_control()
    if previous is not None:
        mujoco.set_mjcb_control(None)
    try:
        yield
    finally:
        if previous is not None and (previous is not _dispatch or _handlers):
            mujoco.set_mjcb_control(previous)
