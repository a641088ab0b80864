"""The native engine: the closed loop and the hydrodynamics compiled with numba.

``simulation.engine = "native"`` (the default) runs :mod:`auv_mj.native.loop`'s drivers with
the run's own components compiled as written (:mod:`auv_mj.native.pure`): the controller's
``step`` and ``log``, the trajectory's ``sample``, eq. (40), the step's bookkeeping, and for
a 6-DOF vehicle flown through :class:`auv_mj.horizontal6.HorizontalView` its autopilot and
allocation; the hydrodynamics callback (:mod:`auv_mj.native.hydro`) compiles the Python
handlers' pure functions. A component outside the compilable subset runs the Python loop with
the compiled hydrodynamics, and the run says why. ``"python"`` is the reference engine;
``docs/performance.md`` has the speed.

Importing this package does not import numba; :func:`problem` says whether compiled code can
run here (numba installed, MuJoCo's library found and readable, ``AUV_MJ_NATIVE`` not 0).
"""

from __future__ import annotations

import functools


@functools.cache
def problem() -> str | None:
    """Why the native engine cannot run in this process, or None when it can."""
    from auv_mj.native import ffi

    return ffi.environment_problem()
