"""Code the user brings (a controller, a trajectory, a plug-in) as the loop and the CLI see
it: who raised, and whether it keeps its declared contract.

- :func:`origin` names the function of user code an exception came out of
  (``MyController.step``), from the traceback, so the one-line error can say it;
- :func:`describe` is the one-line text of such an exception;
- :func:`check_contract` calls a scenario's trajectory and controller once before the run
  (the trajectory's ``sample`` at t = 0, which must be a ``Reference`` of 8 floats, ``step``
  on the initial state and that sample, then ``log`` on what it returned) and checks the
  types and shapes they declare: ``step`` returns ``(command, state, info)`` with
  ``command`` two real numbers (Python ``int``/``float``, or ``numpy.float64``, a ``float``),
  ``log`` as many real numbers as the class declares ``signals``. A controller that breaks it
  is refused with one line naming the class, the method, what was declared and what came
  back (:class:`ContractError`, exit 2), before anything is written; the loop itself then
  adds no check per step. The probe's results are discarded: a controller keeps its state in
  what ``step`` returns (:mod:`auv_mj.controllers.base`), so calling it once changes nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from types import TracebackType
from typing import Any

from auv_mj.errors import InputError

REAL = (int, float)
"""What a command or a logged value may be: Python numbers (``bool`` excluded) and their
subclasses (``numpy.float64`` is a ``float``); ``numpy.float32`` and arrays are not."""


class ContractError(InputError):
    """User code returned what its declaration does not allow (exit 2)."""


def origin(exc: BaseException, caller: str) -> str | None:
    """The qualified name (``MyController.step``) of the method the traceback of ``exc``
    entered from the last frame whose file is ``caller`` (the loop's module file), when it is
    a method of a controller or a trajectory (the components a user brings); None if the
    exception came from the loop itself or from the plant (whose messages say what failed)."""
    # deferred: the CLI imports this module at start-up, the component classes pull numpy
    from auv_mj.controllers.base import Controller
    from auv_mj.trajectories import Trajectory

    tb: TracebackType | None = exc.__traceback__
    callee = None
    while tb is not None:
        if tb.tb_frame.f_code.co_filename == caller:
            callee = tb.tb_next
        tb = tb.tb_next
    if callee is None:
        return None
    owner = callee.tb_frame.f_locals.get("self")
    if not isinstance(owner, Controller | Trajectory):
        return None
    return callee.tb_frame.f_code.co_qualname


def describe(exc: BaseException, caller: str) -> str:
    """``"MyController.step raised SystemExit: 0"``, or ``"ValueError: ..."`` when the loop
    itself raised."""
    what = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    where = origin(exc, caller)
    return f"{where} raised {what}" if where else what


def _kind(value: Any) -> str:
    """A short description of what came back: its type, and its length for a sequence."""
    if isinstance(value, list | tuple):
        inner = ", ".join(type(v).__name__ for v in value[:4])
        more = ", ..." if len(value) > 4 else ""
        return f"a {type(value).__name__} of {len(value)} ({inner}{more})"
    shape = getattr(value, "shape", None)
    if shape is not None:
        return f"a {type(value).__module__}.{type(value).__name__} of shape {tuple(shape)}"
    return f"{type(value).__module__}.{type(value).__qualname__} {value!r:.40}"


def _reals(value: Any, n: int) -> bool:
    return (
        isinstance(value, list | tuple)
        and len(value) == n
        and all(isinstance(v, REAL) and not isinstance(v, bool) for v in value)
    )


def _call(name: str, fn, *args):
    """Call the probed method; whatever it raises (``SystemExit`` and ``KeyboardInterrupt``
    included) is a :class:`ContractError` naming it."""
    try:
        return fn(*args)
    except (Exception, SystemExit, KeyboardInterrupt) as exc:
        what = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        raise ContractError(
            f"{name} raised {what} when called on the initial state (t = 0, before the run)"
        ) from None


def check_contract(scenario) -> None:
    """Call ``scenario``'s controller once (see the module docstring); raise
    :class:`ContractError` naming the class, the method, what was declared and what came
    back if it breaks its declaration."""
    # deferred: the CLI imports this module at start-up, the controller interface pulls numpy
    from auv_mj.controllers.base import LogContext
    from auv_mj.trajectories import Reference, get_trajectory

    controller = scenario.controller()
    cls = type(controller).__qualname__
    params = scenario.controller_params()
    init = scenario.table["initial"]
    meas = (*map(float, init["pose"]), *map(float, init["velocity"]))
    trajectory = get_trajectory(scenario.table["trajectory"])
    where = f"{type(trajectory).__qualname__}.sample"
    ref = _call(where, trajectory.sample, 0.0)
    if not (isinstance(ref, Reference) and _reals(tuple(ref), len(Reference._fields))):
        raise ContractError(
            f"{where} must return an auv_mj.trajectories.Reference of 8 floats (x, y and three "
            f"derivatives of each); it returned {_kind(ref)}"
        )
    state = _call(f"{cls}.initial_state", controller.initial_state, params)
    out = _call(f"{cls}.step", controller.step, meas, ref, state, params, scenario.timestep)
    if not (isinstance(out, tuple | list) and len(out) == 3):
        raise ContractError(
            f"{cls}.step must return (command, new_state, info), a tuple of 3; it returned "
            f"{_kind(out)}"
        )
    command, _, info = out
    if not _reals(command, 2):
        raise ContractError(
            f"{cls}.step must return its command as (tau_u, tau_r), two floats (N, N m); it "
            f"returned {_kind(command)}"
        )
    declared: Sequence = type(controller).signals
    ctx = LogContext(0.0, meas, ref, (0.0, 0.0, 0.0), scenario.vehicle)
    values = _call(f"{cls}.log", controller.log, info, params, ctx)
    if isinstance(values, tuple | list) and not _reals(values, len(declared)):
        names = ", ".join(s.name for s in declared) or "none"
        raise ContractError(
            f"{cls}.log must return {len(declared)} floats, one per declared signal "
            f"({names}); it returned {_kind(values)}"
        )
    if not isinstance(values, tuple | list):
        raise ContractError(
            f"{cls}.log must return a list or tuple of {len(declared)} floats (its declared "
            f"signals); it returned {_kind(values)}"
        )
