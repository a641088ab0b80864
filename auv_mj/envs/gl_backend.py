"""The OpenGL backend MuJoCo renders the env's frames with, chosen before MuJoCo loads it.

MuJoCo's Python bindings pick their OpenGL platform from ``MUJOCO_GL`` once, when ``mujoco``
is imported (``mujoco.rendering.classic.gl_context``); the default, GLFW, needs a display.
Importing :mod:`auv_mj.envs` on Linux with no display (neither ``DISPLAY`` nor
``WAYLAND_DISPLAY``) and no ``MUJOCO_GL`` therefore sets ``MUJOCO_GL`` to the first headless
backend whose library is installed: ``egl`` (libEGL: a GPU driver or Mesa's software EGL,
Debian ``libegl1`` and ``libgl1-mesa-dri``), else ``osmesa`` (libOSMesa). A ``MUJOCO_GL`` the
user set is never changed. The first frame says which backend was chosen
(:func:`auv_mj.envs.rendering.make_renderer`). This module imports no MuJoCo.
"""

from __future__ import annotations

import ctypes.util
import os
import sys

HEADLESS = (("egl", "EGL"), ("osmesa", "OSMesa"))
"""(``MUJOCO_GL`` value, the library it loads), in the order tried."""

CHOSEN: list[str] = []
"""The backend this module set ``MUJOCO_GL`` to, if it set it."""


def has_display() -> bool:
    """True unless this is a Linux machine with neither ``DISPLAY`` nor ``WAYLAND_DISPLAY``
    (macOS and Windows always have a native context)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def headless_backend() -> str | None:
    """The first of :data:`HEADLESS` whose library is installed, or None."""
    for name, library in HEADLESS:
        if ctypes.util.find_library(library):
            return name
    return None


def choose() -> str | None:
    """Set ``MUJOCO_GL`` for a machine without a display, if the user has not; returns the
    backend set, or None."""
    if os.environ.get("MUJOCO_GL") or has_display():
        return None
    name = headless_backend()
    if name is not None:
        os.environ["MUJOCO_GL"] = name
        CHOSEN[:] = [name]
    return name


choose()  # on import: before auv_mj.envs imports mujoco (see the module docstring)
