"""The compiled closed loop: :func:`auv_mj.simulation.run`'s step with no Python between
log blocks, made of the very functions the Python loop calls.

The driver here only sequences and reaches into MuJoCo: it reads the state from ``qpos`` and
``qvel``, calls the run's components (the controller's ``step`` and ``log``, the trajectory's
``sample``, eq. (40) of :mod:`auv_mj.disturbances`, the step's checks and bookkeeping of
:mod:`auv_mj.loop_step`), writes the command into ``ctrl`` and the hydrodynamics' context,
and calls ``mj_step`` (whose control callback is the compiled hydrodynamics of
:mod:`auv_mj.native.hydro`). Those components are compiled as written
(:mod:`auv_mj.native.pure`): a built-in controller and a user's take the same path, and one
that does not compile runs the Python loop with the compiler's reason in its summary.

:func:`planar_driver` makes the loop over the planar hull; :func:`six_dof_driver` the same
loop over a 6-DOF vehicle flown through :class:`auv_mj.horizontal6.HorizontalView` (its state
read from the free joint, the depth autopilot and the allocation of ``controllers/depth.py``,
the fin commands and the ideal wrench into the 6-DOF hydrodynamics' context, the view's
:data:`auv_mj.signals.SIX_DOF_SIGNALS` after the controller's columns). With an ocean current
(``with_field``, a constant of the driver) either driver holds the field's block at every
step and logs the current's columns (:func:`auv_mj.current_step.current_columns`), as the
Python loop does. A driver returns to
Python when a block of rows is full, at every ``stop``/progress poll point and when the run
ends, so :mod:`auv_mj.simulation` hands blocks to the sinks at exactly the steps the Python
loop does, and polls ``stop()`` at the multiples of its poll interval (the Python loop's,
:data:`auv_mj.simulation.POLL_STEPS`, gives the same steps; by default it polls every
:data:`auv_mj.simulation.NATIVE_POLL_STEPS`, each return waiting for the GIL).
"""

from __future__ import annotations

import dataclasses
import inspect
import math

import mujoco
import numba
import numpy as np
from numba import literal_unroll, types
from numba.extending import overload

from auv_mj.attitude import free_body_velocity, rotation_to_euler
from auv_mj.controllers.base import LogContext
from auv_mj.controllers.depth import (
    AutopilotState,
    DepthAutopilot,
    autopilot_step,
    ideal_wrench,
)
from auv_mj.current_step import current_columns
from auv_mj.disturbances import Disturbance, disturbance, noise_index
from auv_mj.dynamics import body_velocity
from auv_mj.horizontal6 import HorizontalView
from auv_mj.limits import INPUT_LIMIT
from auv_mj.loop_step import (
    BAD_INPUT,
    BAD_LOG,
    CONTINUE,
    DIVERGED,
    DONE,
    FULL,
    RESET,
    RUNAWAY,
    StepMetrics,
    accumulate,
    clamp,
    command_ok,
    loop_row,
    state_ok,
)
from auv_mj.native import ffi, fields, hydro, pure
from auv_mj.native.compile import (
    BAD_QACC_OFFSET,
    BAD_QPOS_OFFSET,
    as_pointer,
    int32_at,
    mj_step,
    mju_normalize4,
    mju_quat2Mat,
)
from auv_mj.native.views import view
from auv_mj.signals import unwrap_to

BAD_QPOS, BAD_QACC = mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQACC


@pure.has_overload
def _put(row, j, values):
    """``values`` (a tuple, possibly named or empty) into ``row`` from column ``j``; returns
    the next column."""
    for value in values:
        row[j] = value
        j += 1
    return j


@overload(_put)
def _put_compiled(row, j, values):
    if len(values) == 0:
        return lambda row, j, values: j
    if isinstance(values, types.UniTuple | types.NamedUniTuple):

        def homogeneous(row, j, values):
            for i in range(len(values)):
                row[j + i] = values[i]
            return j + len(values)

        return homogeneous

    def heterogeneous(row, j, values):
        for value in literal_unroll(values):
            row[j] = value
            j += 1
        return j

    return heterogeneous


def _write_row(buf, rows, head, values, extra):
    """The loop's columns ``head``, the controller's ``values`` and ``extra`` into row
    ``rows`` of ``buf``; returns how many columns were written."""
    row = buf[rows]
    return _put(row, _put(row, _put(row, 0, head), values), extra)


def _mujoco_reset(d, warned):
    """Whether MuJoCo has reset the state since the run began (it does when it finds a
    position or an acceleration unstable: a warning, no error)."""
    return int32_at(d + BAD_QPOS_OFFSET) + int32_at(d + BAD_QACC_OFFSET) != warned


def _commander(control, sample):
    """The step's controller part with these components: sample the path, latch eq. (40)'s
    noise into the hydrodynamics' context, step the controller, clamp its command."""

    def command(t, meas, ctx, noise, ts, path, ctl, params, cstate, dt, limits):
        ref = sample(path, t)
        i = noise_index(t, ts, noise.shape[0] - 1)
        held = (noise[i, 0], noise[i, 1], noise[i, 2])
        ctx[hydro.NOISE], ctx[hydro.NOISE + 1], ctx[hydro.NOISE + 2] = held
        raw, cstate, info = control(ctl, meas, ref, cstate, params, dt)
        tau_u, tau_r = clamp(raw[0], raw[1], limits)
        return ref, held, cstate, info, tau_u, tau_r

    return command


def _logger(log):
    """A logged row with this ``log``: the loop's columns (the true disturbance of eq. (40)
    at the measured velocity), the controller's, then ``extra``; returns how many columns
    it wrote."""

    def row(buf, rows, t, meas, ref, ell, tau_u, tau_r, held, dist, vehicle, ctl, info,
            params, extra):  # fmt: skip
        tau_d = disturbance(t, (meas[3], meas[4], meas[5]), dist, vehicle, held)
        values = log(ctl, info, params, LogContext(t, meas, ref, tau_d, vehicle))
        head = loop_row(t, meas, ref, ell, tau_u, tau_r, tau_d)
        return _write_row(buf, rows, head, values, extra)

    return row


def _current_logger(log):
    """:func:`_logger` for a run with a current field (the block ``field``,
    :mod:`auv_mj.native.fields`): the controller logs with the total disturbance tau_d + tau_c
    and the row ends with the current's columns, as the Python loop logs them
    (:func:`auv_mj.current_step.current_columns`)."""

    def row(buf, rows, t, meas, ref, ell, tau_u, tau_r, held, dist, vehicle, ctl, info,
            params, extra, field):  # fmt: skip
        tau_d = disturbance(t, (meas[3], meas[4], meas[5]), dist, vehicle, held)
        sample = fields.field_sample(np.int64(field.ctypes.data), t, meas[0], meas[1])
        total, columns = current_columns(sample, meas, tau_d, vehicle)
        values = log(ctl, info, params, LogContext(t, meas, ref, total, vehicle))
        head = loop_row(t, meas, ref, ell, tau_u, tau_r, tau_d)
        out = buf[rows]
        return _put(out, _write_row(buf, rows, head, values, extra), columns)

    return row


def _row_logger(log, with_field):
    """A logged row: :func:`_logger`'s, or :func:`_current_logger`'s with a current
    (``with_field``, a constant as in :func:`planar_driver`: a run without one compiles no
    current code), ending with ``extra``."""
    logged, logged_current = _logger(log), _current_logger(log)

    def row(buf, rows, t, meas, ref, ell, tau_u, tau_r, held, dist, vehicle, ctl, info,
            params, extra, field):  # fmt: skip
        if with_field:
            return logged_current(buf, rows, t, meas, ref, ell, tau_u, tau_r, held, dist,
                                  vehicle, ctl, info, params, extra, field)  # fmt: skip
        return logged(buf, rows, t, meas, ref, ell, tau_u, tau_r, held, dist, vehicle, ctl,
                      info, params, extra)  # fmt: skip

    return row


def planar_driver(control, log, sample, with_field):
    """The compiled loop over the planar hull for these components (:func:`pure.bind` forms
    of the controller's ``step`` and ``log`` and the trajectory's ``sample``), with an ocean
    current's field if ``with_field`` (a constant: a run without one compiles no current
    code)."""
    command, logged = _commander(control, sample), _row_logger(log, with_field)

    def advance(
        m, d, step_first, k, n_steps, return_at, dt, log_every,
        qpos, qvel, ctrl, warned, ctx, noise, ts,
        path, ctl, params, cstate, limits, caps, acc, buf, rows, vehicle, dist, ell, out,
        field,
    ):  # fmt: skip
        """Steps k, k+1, ... (after ``mj_step`` if ``step_first``) until a return point:
        the step ``return_at`` (after its logging, before its ``mj_step``), a full ``buf``,
        the end, or a divergence. Returns (k, rows, code, cstate, acc); ``out`` holds the
        state or command that diverged. ``field`` is a current's block (``with_field``), held
        at every step as :meth:`auv_mj.currents.CurrentField.hold` holds it."""
        mp, dp = as_pointer(m), as_pointer(d)
        stepping = step_first
        while True:
            if stepping:
                mj_step(mp, dp)
                k += 1
            stepping = True
            if k == n_steps:
                return k, rows, DONE, cstate, acc
            t = k * dt
            x, y, psi = qpos[0], qpos[1], qpos[2]
            r = qvel[2]
            u, v = body_velocity(psi, qvel[0], qvel[1])
            meas = (x, y, psi, u, v, r)
            reset = _mujoco_reset(d, warned)
            if not state_ok(u, v, r) or reset:
                out[0], out[1], out[2], out[3], out[4], out[5] = meas
                return k, rows, RESET if reset else DIVERGED, cstate, acc
            if with_field:
                field[fields.HELD] = t
            ref, held, cstate, info, tau_u, tau_r = command(
                t, meas, ctx, noise, ts, path, ctl, params, cstate, dt, limits
            )
            if not command_ok(tau_u, tau_r):
                out[0], out[1] = tau_u, tau_r
                return k, rows, RUNAWAY, cstate, acc
            ctrl[0] = tau_u
            ctrl[1] = tau_r
            acc = accumulate(acc, tau_u, tau_r, caps)
            full = False
            if k % log_every == 0:
                written = logged(buf, rows, t, meas, ref, ell, tau_u, tau_r, held, dist,
                                 vehicle, ctl, info, params, (), field)  # fmt: skip
                if written != buf.shape[1]:
                    return k, rows, BAD_LOG, cstate, acc
                rows += 1
                full = rows == buf.shape[0]
            if full or k == return_at:
                return k, rows, FULL if full else CONTINUE, cstate, acc

    return advance


def _state6(qpos, qvel, work):
    """(x, y, z, phi, theta, psi, u, v, w, p, q, r) of ``SixDofPlant.state6`` from a free
    joint's qpos (position, quaternion) and qvel (world linear, body angular velocity): the
    Euler angles by :func:`auv_mj.plant.rotation_to_euler` of ``mju_quat2Mat`` of qpos's
    quaternion and :func:`auv_mj.plant.free_body_velocity` with R from the normalised
    quaternion, as ``state6`` computes them."""
    raw, rot, unit = work[0:9], work[9:18], work[18:22]
    mju_quat2Mat(as_pointer(raw.ctypes.data), as_pointer(qpos.ctypes.data + 24))
    phi, theta, psi = rotation_to_euler(raw.reshape((3, 3)))
    unit[0], unit[1], unit[2], unit[3] = qpos[3], qpos[4], qpos[5], qpos[6]
    mju_normalize4(as_pointer(unit.ctypes.data))
    mju_quat2Mat(as_pointer(rot.ctypes.data), as_pointer(unit.ctypes.data))
    u, v, w, p, q, r = free_body_velocity(rot, qvel)
    return qpos[0], qpos[1], qpos[2], phi, theta, psi, u, v, w, p, q, r


WORK_SIZE = 22  # _state6's scratch: two rotations (9 each), a unit quaternion


def six_dof_driver(control, log, sample, allocate, with_field):
    """:func:`planar_driver` on a 6-DOF vehicle through its
    :class:`auv_mj.horizontal6.HorizontalView`; ``allocate`` is the :func:`pure.bind` form
    of the view's allocation's ``apply``; ``with_field`` as there."""
    command, logged = _commander(control, sample), _row_logger(log, with_field)

    def advance6(
        m, d, step_first, k, n_steps, return_at, dt, log_every,
        qpos, qvel, act, ctrl, warned, ctx, noise, ts,
        path, ctl, params, cstate, limits, caps, acc, buf, rows, vehicle, dist, ell, out,
        six, depth, alloc, pilot, psi, rudder_cmd, ids, view_dt, view_log, work,
        field,
    ):  # fmt: skip
        """:func:`planar_driver`'s ``advance`` through the view: its state (psi unwrapped
        from ``psi``), the controller, then its ``set_input`` (the autopilot on ``depth``
        with state ``pilot``, the allocation, rpm into ``ctrl``, the fin commands and the
        ideal wrench into the hydrodynamics' context) and, if ``view_log``, its
        ``log_row``. Returns (k, rows, code, cstate, acc, pilot, psi, rudder_cmd), and
        :data:`BAD_INPUT` (``out`` = rpm, rudder and stern commands) where
        ``SixDofPlant.set_input`` would raise."""
        mp, dp = as_pointer(m), as_pointer(d)
        prop, act_r, act_s = ids[0], ids[1], ids[2]
        stepping = step_first
        while True:
            if stepping:
                mj_step(mp, dp)
                k += 1
            stepping = True
            if k == n_steps:
                return k, rows, DONE, cstate, acc, pilot, psi, rudder_cmd
            t = k * dt
            x, y, z, phi, theta, psi6, u, v, w, p, q, r = _state6(qpos, qvel, work)
            psi = unwrap_to(psi, psi6)
            delta_r, delta_s = act[act_r], act[act_s]
            rpm = min(max(ctrl[prop], -six.rpm_max), six.rpm_max)
            meas = (x, y, psi, u, v, r)
            reset = _mujoco_reset(d, warned)
            if not state_ok(u, v, r) or reset:
                out[0], out[1], out[2], out[3], out[4], out[5] = meas
                return k, rows, RESET if reset else DIVERGED, cstate, acc, pilot, psi, rudder_cmd
            if with_field:
                field[fields.HELD] = t
            ref, held, cstate, info, tau_u, tau_r = command(
                t, meas, ctx, noise, ts, path, ctl, params, cstate, dt, limits
            )
            if not command_ok(tau_u, tau_r):
                out[0], out[1] = tau_u, tau_r
                return k, rows, RUNAWAY, cstate, acc, pilot, psi, rudder_cmd
            # HorizontalView.set_input
            stern, pilot = autopilot_step(z, theta, q, view_dt, depth, pilot)
            n_cmd, rudder, ideal = allocate(alloc, tau_u, tau_r, u, six, depth.u_min)
            rudder_cmd = rudder
            if not (abs(n_cmd) < INPUT_LIMIT and abs(rudder) < INPUT_LIMIT
                    and abs(stern) < INPUT_LIMIT):  # fmt: skip
                out[0], out[1], out[2] = n_cmd, rudder, stern
                return k, rows, BAD_INPUT, cstate, acc, pilot, psi, rudder_cmd
            ctrl[prop] = n_cmd
            ctx[hydro.S_COMMAND], ctx[hydro.S_COMMAND + 1] = rudder, stern
            wrench = ideal_wrench(ideal)
            for j in range(6):
                ctx[hydro.S_IDEAL + j] = wrench[j]
            acc = accumulate(acc, tau_u, tau_r, caps)
            full = False
            if k % log_every == 0:
                extra = (z, depth.depth, phi, theta, pilot.theta_d, w, p, q,
                         delta_r, delta_s, rudder_cmd, rpm)  # fmt: skip
                if view_log:  # a branch each: a tuple of the view's columns and () are two types
                    written = logged(buf, rows, t, meas, ref, ell, tau_u, tau_r, held, dist,
                                     vehicle, ctl, info, params, extra, field)  # fmt: skip
                else:
                    written = logged(buf, rows, t, meas, ref, ell, tau_u, tau_r, held, dist,
                                     vehicle, ctl, info, params, (), field)  # fmt: skip
                if written != buf.shape[1]:
                    return k, rows, BAD_LOG, cstate, acc, pilot, psi, rudder_cmd
                rows += 1
                full = rows == buf.shape[0]
            if full or k == return_at:
                code = FULL if full else CONTINUE
                return k, rows, code, cstate, acc, pilot, psi, rudder_cmd

    return advance6


# --- which runs the compiled loop can take ------------------------------------------------------


def _method(obj, name: str, arity: int):
    return pure.bind(pure.method(type(obj), name), arity)


def _self_view(obj):
    """What a component's method gets as ``self`` in compiled code: the view of a dataclass
    instance, None for any other object (a method that reads ``self`` then does not
    compile)."""
    return view(obj) if dataclasses.is_dataclass(obj) else None


def missing(controller, trajectory, disturbance, plant) -> str | None:
    """Why the compiled loop cannot run these components, before anything is compiled (None:
    it may; whether the components compile is found by compiling them)."""
    if isinstance(plant, HorizontalView):
        why = _view_missing(plant)
        if why is not None:
            return why
    elif not plant.hydro.planar:
        return (
            "the compiled loop steers the planar hull only (x, y, psi; u, v, r), or a 6-DOF "
            "vehicle through auv_mj.horizontal6.HorizontalView"
        )
    if not plant.hydro.native_ready:
        why = plant.hydro.native_why
        return why or "the plant's hydrodynamics have no compiled form"
    if type(disturbance) is not Disturbance:
        return "the disturbance has no compiled form (only eq. (40)'s Disturbance has)"
    try:
        pure.method(type(controller), "step")
        pure.method(type(controller), "log")
        pure.method(type(trajectory), "sample")
    except pure.NotCompilable as exc:
        return str(exc)
    return None


def _view_missing(view6: HorizontalView) -> str | None:
    """Why the compiled loop cannot fly this view of a 6-DOF vehicle (None: it can)."""
    for name in ("state", "set_input", "log_row"):
        if getattr(type(view6), name) is not getattr(HorizontalView, name):
            return f"{type(view6).__name__} overrides HorizontalView.{name} (no compiled form)"
    if type(view6.autopilot) is not DepthAutopilot:
        return f"the depth autopilot {type(view6.autopilot).__name__} has no compiled form"
    native = view6.hydro.native
    if native is None or not native.six_dof:
        return "the 6-DOF vehicle's hydrodynamics have no compiled form"
    return None


def compiled_run(
    plant, controller, params, trajectory, disturbance, scenario, width
) -> Compiled:
    """The compiled loop of a run whose components :func:`missing` accepts: :class:`Compiled`
    for the planar hull, :class:`Compiled6` for a 6-DOF vehicle's
    :class:`auv_mj.horizontal6.HorizontalView`."""
    cls = Compiled6 if isinstance(plant, HorizontalView) else Compiled
    return cls(plant, controller, params, trajectory, disturbance, scenario, width)


class Compiled:
    """One run's compiled loop and its arguments (by the driver's parameter names), built
    from the objects the Python loop uses (the plant, the controller and its params, the
    trajectory, the disturbance)."""

    def __init__(self, plant, controller, params, trajectory, disturbance, scenario, width):
        self._components = (
            _method(controller, "step", 5),
            _method(controller, "log", 3),
            _method(trajectory, "sample", 1),
        )
        data = plant.data
        warnings = data.warning
        limits = scenario.input_limits
        self.args = {
            "m": plant.model._address, "d": data._address, "step_first": False, "k": 0,
            "n_steps": round(scenario.t_end / scenario.timestep), "return_at": 0,
            "dt": scenario.timestep, "log_every": scenario.log_every,
            "qpos": data.qpos, "qvel": data.qvel, "ctrl": data.ctrl,
            "warned": sum(warnings[int(w)].number for w in (BAD_QPOS, BAD_QACC)),
            "ctx": plant.hydro.native.array,
            "noise": np.ascontiguousarray(disturbance.samples, dtype=float),
            "ts": float(disturbance.params.noise_sample_time),
            "path": _self_view(trajectory), "ctl": _self_view(controller),
            "params": view(params), "cstate": controller.initial_state(params),
            "limits": None if limits is None else tuple(float(x) for x in limits),
            "caps": tuple(float(x) for x in scenario.tau_max), "acc": StepMetrics(),
            "buf": None, "rows": 0,
            "vehicle": view(disturbance.vehicle), "dist": view(disturbance.params),
            "ell": float(controller.reference_offset(params)), "out": np.zeros(6),
        }  # fmt: skip
        block = plant.hydro.native.field  # a current's fields.FieldBlock, or None
        self.args["field"] = fields.NO_FIELD if block is None else block.array
        self._with_field = block is not None
        self.out = self.args["out"]

    def _driver(self):
        return pure.specialise(planar_driver, *self._components, self._with_field)

    def prepare(self, buf) -> str:
        """Compile the driver for this run's arguments (or load it from the disk cache, one
        process at a time); "" when it compiled, else the compiler's reason in one line
        (the run then takes the Python loop)."""
        self.args["buf"] = buf
        driver = self._driver()
        names = inspect.signature(driver.py_func).parameters
        try:
            signature = tuple(numba.typeof(self.args[name]) for name in names)
            with ffi.compile_lock():
                driver.compile(signature)
        except Exception as exc:  # numba's errors: the components are not in the subset
            return f"not compiled: {pure.compile_error(exc)}"
        return ""

    def advance(self, step_first: bool, k: int, buf, rows: int, poll_every: int, polled: bool):
        """Steps from k (after ``mj_step`` if ``step_first``) to the next poll point (a
        multiple of ``poll_every``, if ``polled``), a full ``buf``, the end or a divergence;
        returns (k, rows, code). :meth:`prepare` first."""
        args = self.args
        k_next = k + 1 if step_first else k
        return_at = -(-k_next // poll_every) * poll_every if polled else args["n_steps"]
        args.update(step_first=step_first, k=k, return_at=return_at, buf=buf, rows=rows)
        return self._keep(self._driver()(**args))

    def _keep(self, result):
        k, rows, code, self.args["cstate"], self.args["acc"] = result
        return k, rows, code

    @staticmethod
    def finish(buf: np.ndarray, start: int, stop: int) -> None:
        """Fill the tracking-error columns of rows [start, stop) with CPython's math.hypot
        (correctly rounded by 3.11's own algorithm; numba's, numpy's and the C library's
        round differently in the last bit for about 0.5 % of arguments, and the engines are
        meant to write the same bytes). The differences are IEEE subtractions, the same in
        numpy as in Python."""
        rows = buf[start:stop]
        x, y, xd, yd, xr, yr = (rows[:, i] for i in (1, 2, 7, 8, 10, 11))
        hypot = math.hypot
        rows[:, 14] = list(map(hypot, (x - xd).tolist(), (y - yd).tolist()))
        rows[:, 15] = list(map(hypot, (xr - xd).tolist(), (yr - yd).tolist()))

    def accumulated(self) -> tuple[int, int, float, float]:
        """(over_u, over_r, tv_u, tv_r): the per-step metrics of the run."""
        a = self.args["acc"]
        return int(a.over_u), int(a.over_r), float(a.tv_u), float(a.tv_r)


class Compiled6(Compiled):
    """:class:`Compiled` through a 6-DOF vehicle's view: the view's heading, autopilot state
    and rudder command copied back to the Python objects at every return, so the view reads
    as the Python loop leaves it."""

    def __init__(self, view6, controller, params, trajectory, disturbance, scenario, width):
        super().__init__(view6, controller, params, trajectory, disturbance, scenario, width)
        self._components = (*self._components, _method(view6.allocation, "apply", 5))
        six = view6.plant
        pilot = view6.autopilot
        self._view = view6
        self.args.update(
            act=view6.data.act, six=view(six.hydrodynamics), depth=view(view6.depth),
            alloc=_self_view(view6.allocation),
            pilot=AutopilotState(pilot.integral, pilot.theta_d), psi=float(view6._psi),
            rudder_cmd=float(view6._rudder_cmd),
            ids=np.array([six._prop, *six._fins], dtype=np.int64), view_dt=float(view6.dt),
            view_log=scenario.six_dof is not None, work=np.zeros(WORK_SIZE),
        )  # fmt: skip

    def _driver(self):
        return pure.specialise(six_dof_driver, *self._components, self._with_field)

    def _keep(self, result):
        k, rows, code, cstate, acc, pilot, psi, rudder_cmd = result
        self.args.update(pilot=pilot, psi=psi, rudder_cmd=rudder_cmd)
        out = super()._keep((k, rows, code, cstate, acc))
        self._sync()
        return out

    def _sync(self) -> None:
        """The view's and the plant's Python state as the Python loop would have left it."""
        view6, args, ctx = self._view, self.args, self.args["ctx"]
        view6._psi, view6._rudder_cmd = float(args["psi"]), float(args["rudder_cmd"])
        view6.autopilot.integral = float(args["pilot"].integral)
        view6.autopilot.theta_d = float(args["pilot"].theta_d)
        plant = view6.plant.hydro
        plant.fin_command[:] = ctx[hydro.S_COMMAND : hydro.S_COMMAND + 2].tolist()
        plant.ideal[:] = ctx[hydro.S_IDEAL : hydro.S_IDEAL + 6].tolist()

    def input_error(self) -> Exception:
        """The error ``SixDofPlant.set_input`` raises for the inputs of a :data:`BAD_INPUT`
        return (the Python loop stops with it)."""
        rpm, rudder, stern = self.out[:3].tolist()
        try:
            self._view.plant.set_input(rpm, rudder, stern)
        except ValueError as exc:
            return exc
        return ValueError(
            f"plant input refused: rpm = {rpm!r}, delta_r = {rudder!r}, delta_s = {stern!r}"
        )
