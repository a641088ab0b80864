"""The closed loop: a controller from ``controllers/`` driving the MuJoCo plant, every step.

At every physics step k (time t = k dt): measure the plant state, sample the desired
trajectory, latch the disturbance noise, call the controller's ``step`` (its own states,
xi and tau_c for CT, advance by forward Euler over the step with the measurement held, as
:mod:`controllers.ct` documents), apply the command (held over the step, clamped if the
scenario's actuators clamp), log every ``log_every``-th step, then ``mj_step``. The
disturbance of eq. (40) itself is evaluated inside the hydrodynamics callback at every
integrator stage.

Memory does not grow with the run's length: logged samples are collected in blocks of
:data:`BLOCK_ROWS` rows and each full block is handed to ``sink`` (the CSV writer, the Rerun
recorder, the figures' decimator) and to a :class:`auv_mj.outputs.MetricsAccumulator`, which
keeps only what the metrics need (the last 100 s and running reductions). Metrics that must
see every step (time above the actuator limits, total variation of the inputs) are
accumulated in the loop. Only a run given no sink keeps every sample in
:attr:`RunResult.columns` (for library use and tests; ``keep_columns`` overrides).

The run stops at once, keeping what was logged, when the state runs away or turns non-finite,
when the controller's command does (status ``diverged``), or when ``stop()`` says so (status
``interrupted``). An exception in the loop (the MuJoCo callback, the controller, ...) raises
:class:`SimulationError` carrying the partial :class:`RunResult` (status ``error``); an
exception in a sink raises :class:`OutputError`.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable, Iterator, Mapping

import mujoco
import numpy as np

from auv_mj import controllers
from auv_mj.callbacks import CallbackError
from auv_mj.controllers.base import LogContext
from auv_mj.current_step import current_columns
from auv_mj.disturbances import Disturbance
from auv_mj.horizontal6 import HorizontalView
from auv_mj.limits import SPEED_LIMIT
from auv_mj.loop_step import (
    BAD_INPUT,
    BAD_LOG,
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
from auv_mj.outputs import MetricsAccumulator
from auv_mj.plant import Plant
from auv_mj.results import RunResult
from auv_mj.scenario import Scenario
from auv_mj.signals import LOOP_SIGNALS, SIX_DOF_PANELS, SIX_DOF_SIGNALS, Schema
from auv_mj.trajectories import get_trajectory
from auv_mj.usercode import describe

BLOCK_ROWS = 2000  # logged rows per block handed to the sinks
POLL_STEPS = 100  # stop() is polled at least every this many steps (about 5 ms of wall time)

Block = Mapping[str, np.ndarray]


def schema_for(kind: str | Scenario) -> Schema:
    """The signals a run logs: the loop's, then the controller's (of the controller ``kind``,
    or of a scenario's), then, for a scenario with an ocean current, the current's
    (:data:`auv_mj.signals.CURRENT_SIGNALS`; a run without one keeps its columns)."""
    if isinstance(kind, Scenario):
        schema = controllers.get(kind.kind).schema()
        if kind.six_dof is not None:
            schema = schema.with_environment(SIX_DOF_SIGNALS, SIX_DOF_PANELS)
        return schema.with_current() if kind.has_current else schema
    return controllers.get(kind).schema()


def columns_for(kind: str | Scenario) -> tuple[str, ...]:
    """The logged columns (CSV header) of a run with controller ``kind`` (or of a scenario)."""
    return schema_for(kind).names


def expected_rows(scenario: Scenario) -> int:
    """Rows a run of ``scenario`` logs when it runs to the end."""
    n_steps = round(scenario.t_end / scenario.timestep)
    return -(-n_steps // scenario.log_every)


class SimulationError(RuntimeError):
    """The simulation failed (an exception in the MuJoCo callback, the controller, the
    trajectory, ...). :attr:`result` holds what was simulated until then (status ``error``);
    every logged sample up to the failure has been handed to the sink."""

    def __init__(self, message: str, result: RunResult):
        super().__init__(message)
        self.result = result


class OutputError(RuntimeError):
    """A sink failed (e.g. the disk is full): what it was writing may be incomplete."""


def _fmt(*values: float) -> str:
    return ", ".join(f"{v:.3g}" for v in values)


def run(
    scenario: Scenario,
    *,
    sink: Callable[[Block], None] | None = None,
    progress: Callable[[float], None] | None = None,
    stop: Callable[[], bool] | None = None,
    plant: Plant | None = None,
    keep_columns: bool | None = None,
) -> RunResult:
    """Simulate ``scenario``; returns a :class:`RunResult`.

    ``sink(block)`` receives the logged samples in blocks of at most :data:`BLOCK_ROWS` rows
    as the run goes (fresh arrays: a sink may keep them); ``progress(t)`` is called about
    every 2 % of the run; ``stop()`` is polled at least every :data:`POLL_STEPS` steps and ends
    the run early (status ``interrupted``) when it returns True. The run also stops, status
    ``diverged``, when the state becomes non-finite or a speed exceeds :data:`SPEED_LIMIT`,
    when the command becomes non-finite or exceeds :data:`INPUT_LIMIT`, or when MuJoCo flags
    the acceleration as unstable. ``keep_columns`` (default: only when there is no sink)
    keeps every sample in :attr:`RunResult.columns`; otherwise it is None and memory stays
    bounded whatever ``t_end``.

    Raises :class:`SimulationError` (with the partial result) when the simulation itself
    raises, :class:`OutputError` when ``sink`` does; the MuJoCo callback is removed either way.
    """
    dt = scenario.timestep
    n_steps = round(scenario.t_end / dt)
    log_every = scenario.log_every
    six_dof = scenario.six_dof  # (autopilot params, allocation) for a 6-DOF vehicle
    plant, disturbance, field, trajectory, controller, params = components(scenario, plant)
    view_row = plant.log_row if six_dof is not None else None
    vehicle = plant.params
    ell = controller.reference_offset(params)  # the reference point of eq. (6)
    step_controller, log_controller = controller.step, controller.log
    cstate = controller.initial_state(params)
    limits = scenario.input_limits
    caps = scenario.tau_max

    names = schema_for(scenario).names
    width = len(names)
    summary = MetricsAccumulator(controller.estimates)
    if keep_columns is None:
        keep_columns = sink is None
    kept: list[np.ndarray] | None = [] if keep_columns else None
    buf = np.empty((BLOCK_ROWS, width))
    rows = 0  # rows filled in buf
    acc = StepMetrics()
    status, message = "ok", ""
    report_every = max(1, n_steps // 50)
    poll_every = min(report_every, POLL_STEPS)
    model, data = plant.model, plant.data
    # MuJoCo resets the state to the model's rest pose when it finds a position or an
    # acceleration "Nan, Inf or huge" (a warning, no error): its warning counters tell
    bad_pos = data.warning[int(mujoco.mjtWarning.mjWARN_BADQPOS)]
    bad_acc = data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)]
    warned = bad_pos.number + bad_acc.number
    mj_step = mujoco.mj_step
    wall0 = time.perf_counter()

    def flush() -> None:
        """Hand the filled rows of ``buf`` to the reductions and the sink; start a new buffer."""
        nonlocal buf, rows
        if rows == 0:
            return
        full = buf[:rows]
        buf, rows = np.empty((BLOCK_ROWS, width)), 0
        emit(full)

    def emit(full: np.ndarray) -> None:
        block = {name: full[:, i] for i, name in enumerate(names)}
        summary(block)
        if kept is not None:
            kept.append(full)
        if sink is not None:
            try:
                sink(block)
            except Exception as exc:
                t0 = float(full[0, 0])
                raise OutputError(
                    f"writing the outputs failed (block from t = {t0:.3f} s): "
                    f"{type(exc).__name__}: {exc}"
                ) from exc

    def result(steps: int) -> RunResult:
        columns = None
        if kept is not None:
            table = np.concatenate(kept) if kept else np.empty((0, width))
            columns = {name: table[:, i] for i, name in enumerate(names)}
        return RunResult(
            scenario=scenario,
            columns=columns,
            steps=steps,
            status=status,
            message=message,
            wall_time=time.perf_counter() - wall0,
            limit_time=(acc.over_u * dt, acc.over_r * dt),
            total_variation=(acc.tv_u, acc.tv_r),
            summary=summary,
            engine=engines,
            engine_reason=reason,
        )

    k = 0
    t = 0.0
    compiled, reason = compiled_loop(scenario, (plant, disturbance, field, trajectory,
                                                controller, params), buf)  # fmt: skip
    engines = ("native" if compiled is not None else "python", plant.hydro_engine)
    # MuJoCo's own warnings (printed to stdout and appended to MUJOCO_LOG.TXT in the working
    # folder by default) are collected instead, and the first is quoted if the run diverges
    with _warnings_collected() as mj_warnings:
        try:
            with plant:
                if compiled is not None:
                    k = 0
                    step_first = False
                    next_report = 0
                    polled = stop is not None or progress is not None
                    while True:
                        start = rows
                        k, rows, code = compiled.advance(
                            step_first, k, buf, rows, poll_every, polled
                        )
                        compiled.finish(buf, start, rows)
                        step_first = True
                        t = k * dt
                        if code == FULL:
                            flush()
                        elif code in (DIVERGED, RESET):
                            meas = tuple(compiled.out[:6].tolist())
                            status = "diverged"
                            reset = code == RESET
                            message = _divergence_message(t, meas, reset)
                            if reset and mj_warnings:
                                message += f" (MuJoCo: {' '.join(mj_warnings[0].split())})"
                            break
                        elif code == RUNAWAY:
                            status = "diverged"
                            message = _runaway_message(t, *compiled.out[:2].tolist())
                            break
                        elif code == BAD_INPUT:  # the 6-DOF plant refuses it
                            raise compiled.input_error()
                        elif code == BAD_LOG:
                            raise ValueError(
                                f"{type(controller).__name__}.log returned other than the "
                                f"{width - len(LOOP_SIGNALS)} values its signals declare"
                            )
                        if code == DONE:
                            break
                        if progress is not None and k >= next_report:
                            progress(t)
                            next_report = k + report_every
                        if stop is not None and k % poll_every == 0 and stop():
                            status, message = "interrupted", f"interrupted at t = {t:.3f} s"
                            break
                    acc = compiled.args["acc"]
                else:  # the Python loop: the reference, and any component
                    for k in range(n_steps):
                        t = k * dt
                        meas = plant.state
                        x, y, _, u, v, r = meas
                        reset = bad_pos.number + bad_acc.number != warned
                        if not state_ok(u, v, r) or reset:
                            status = "diverged"
                            message = _divergence_message(t, meas, reset)
                            if reset and mj_warnings:
                                message += f" (MuJoCo: {' '.join(mj_warnings[0].split())})"
                            break
                        ref = trajectory.sample(t)
                        disturbance.hold(t)
                        if field is not None:
                            field.hold(t)
                        command, cstate, info = step_controller(meas, ref, cstate, params, dt)
                        tau_u, tau_r = command
                        tau_u, tau_r = clamp(tau_u, tau_r, limits)
                        if not command_ok(tau_u, tau_r):
                            status = "diverged"
                            message = _runaway_message(t, tau_u, tau_r)
                            break
                        plant.set_input(tau_u, tau_r)
                        acc = accumulate(acc, tau_u, tau_r, caps)

                        if k % log_every == 0:
                            tau_d = disturbance(t, (u, v, r))
                            row = list(loop_row(t, meas, ref, ell, tau_u, tau_r, tau_d))
                            if field is None:
                                ctx = LogContext(t, meas, ref, tau_d, vehicle)
                                row += log_controller(info, params, ctx)
                                if view_row is not None:
                                    row += view_row()
                            else:  # the current acts as the body-frame force tau_c on top
                                total, logged = current_columns(
                                    field.sample(t, x, y), meas, tau_d, vehicle
                                )
                                ctx = LogContext(t, meas, ref, total, vehicle)
                                row += log_controller(info, params, ctx)
                                if view_row is not None:
                                    row += view_row()
                                row += logged
                            buf[rows] = row
                            rows += 1
                            if rows == BLOCK_ROWS:
                                flush()
                        if progress is not None and k % report_every == 0:
                            progress(t)
                        if stop is not None and k % poll_every == 0 and stop():
                            status, message = "interrupted", f"interrupted at t = {t:.3f} s"
                            break
                        mj_step(model, data)
                    else:
                        k = n_steps
        except OutputError:
            raise
        except KeyboardInterrupt as exc:  # a signal's GRACE timer (auv_mj.errors), or user code
            if stop is None:
                raise
            if not stop():
                status = "error"
                message = f"simulation failed at t = {t:.3f} s: {describe(exc, __file__)}"
                flush()
                raise SimulationError(message, result(k)) from exc
            status, message = "interrupted", f"interrupted at t = {t:.3f} s"
        except (Exception, SystemExit) as exc:  # SystemExit: user code must not end the program
            status = "error"
            detail = str(exc) if isinstance(exc, CallbackError) else describe(exc, __file__)
            message = f"simulation failed at t = {t:.3f} s: {detail}"
            flush()  # what was simulated up to the failure
            raise SimulationError(message, result(k)) from exc
    flush()
    return result(k)


def components(scenario: Scenario, plant=None) -> tuple:
    """(plant, disturbance, current field, trajectory, controller, params) of a run of
    ``scenario``, set up and reset to its initial state (``plant``: one of its own, e.g. a
    :class:`auv_mj.horizontal6.HorizontalView`, instead of the scenario's vehicle)."""
    six_dof = scenario.six_dof  # (autopilot params, allocation) for a 6-DOF vehicle
    if plant is None:
        plant = Plant.load(
            scenario.vehicle,
            vehicle=scenario.vehicle_model,
            timestep=scenario.timestep,
            integrator=scenario.integrator,
            input_limits=None if six_dof else scenario.input_limits,
            engine=hydro_engine(scenario),
            hydrodynamics=scenario.hydrodynamics,
        )
    if six_dof is not None and not isinstance(plant, HorizontalView):
        plant = HorizontalView(plant, *six_dof, scenario.timestep)  # the planar loop on 6-DOF
    disturbance = Disturbance(scenario.disturbance, plant.params, scenario.t_end)
    plant.set_disturbance(disturbance)
    field = scenario.current_field()  # an ocean current (not the paper), or None
    plant.set_current_field(field)
    init = scenario.table["initial"]
    plant.reset(init["pose"], init["velocity"])
    trajectory = get_trajectory(scenario.table["trajectory"])
    controller, params = scenario.controller(), scenario.controller_params()
    return plant, disturbance, field, trajectory, controller, params


def compiled_loop(scenario: Scenario, parts: tuple, buf: np.ndarray):
    """(the run's compiled loop, ""), or (None, why it takes the Python loop) for the
    :func:`components` ``parts`` and the block buffer ``buf``; compiling (or loading from the
    disk cache) happens here, before anything steps."""
    plant, disturbance, _, trajectory, controller, params = parts
    if scenario.engine != "native":
        return None, ""
    if plant.hydro_engine != "native":
        return None, plant.hydro.native_why or "the hydrodynamics run in Python"
    from auv_mj.native import loop as native_loop  # numba: only when compiled code can run

    why = native_loop.missing(controller, trajectory, disturbance, plant)
    if why is not None:
        return None, why
    compiled = native_loop.compiled_run(
        plant, controller, params, trajectory, disturbance, scenario, buf.shape[1]
    )
    why = compiled.prepare(buf)  # compiles, or says why it does not
    return (None, why) if why else (compiled, "")


_warnings_lock = threading.Lock()
_warning_lists: dict[int, list[str]] = {}  # thread -> the warnings of the run it steps
_warning_previous: list = [None]  # the handler before the first collecting run


def _route_warning(message: str) -> None:
    """MuJoCo's warning handler while runs collect: MuJoCo warns on the thread that steps, so
    each run gets its own (threaded sweeps step several at once)."""
    collected = _warning_lists.get(threading.get_ident())
    if collected is not None:
        collected.append(message)
    elif _warning_previous[0] is not None:
        _warning_previous[0](message)
    else:
        print(f"MuJoCo warning: {message}")


@contextlib.contextmanager
def _warnings_collected() -> Iterator[list[str]]:
    """The MuJoCo warnings raised on this thread during the block."""
    ident, collected = threading.get_ident(), []
    with _warnings_lock:
        if not _warning_lists:
            _warning_previous[0] = mujoco.get_mju_user_warning()
            mujoco.set_mju_user_warning(_route_warning)
        _warning_lists[ident] = collected
    try:
        yield collected
    finally:
        with _warnings_lock:
            del _warning_lists[ident]
            if not _warning_lists:
                mujoco.set_mju_user_warning(_warning_previous[0])
                _warning_previous[0] = None


def _runaway_message(t: float, tau_u: float, tau_r: float) -> str:
    return (
        f"the controller's command ran away at t = {t:.3f} s (tau_u, tau_r = "
        f"{_fmt(tau_u, tau_r)}; state finite); likely cause: controller gains too "
        "large for the timestep (its own states advance by forward Euler): "
        "lower the gains or simulation.timestep"
    )


def hydro_engine(scenario: Scenario) -> str:
    """The hydrodynamics handler a run of ``scenario`` asks for: ``native`` when it asks for
    the native engine and compiled code can run here (:func:`auv_mj.native.problem`); the
    plant still steps in Python a disturbance or a current field with no compiled form
    (:attr:`auv_mj.plant.Hydrodynamics.native_why`)."""
    if scenario.engine != "native":
        return "python"
    from auv_mj import native

    return "native" if native.problem() is None else "python"


def loop_engine(scenario: Scenario) -> str:
    """The loop a run of ``scenario`` takes: ``native`` when its hydrodynamics are compiled
    (:func:`hydro_engine`) and its components compile (:func:`compiled_loop`: found by
    compiling them, once per combination of engine, controller, trajectory, vehicle,
    allocation and current kind in a process), else ``python``. Such runs share no Python
    callback and release the GIL while they step, so a sweep runs them on threads; a Python
    loop, which user code can hold for ever, goes to processes that a signal can end."""
    if hydro_engine(scenario) != "native":
        return "python"
    table = scenario.table
    key = (
        *(repr(table.get(a, {}).get(b)) for a, b in (
            ("simulation", "engine"), ("controller", "kind"), ("vehicle", "model"),
            ("six_dof", "allocation"), ("current", "kind"),
        )),
        repr(table.get("trajectory")),
    )  # fmt: skip
    engine = _LOOP_ENGINES.get(key)
    if engine is None:
        parts = components(scenario)
        compiled, _ = compiled_loop(scenario, parts, np.empty((1, len(schema_for(scenario).names))))
        engine = _LOOP_ENGINES[key] = "native" if compiled is not None else "python"
    return engine


_LOOP_ENGINES: dict[tuple, str] = {}


def _divergence_message(t: float, meas, unstable: bool) -> str:
    u, v, r = meas[3:]
    what = (
        "MuJoCo found the position or acceleration unstable (Nan, Inf or huge) and reset it"
        if unstable
        else "the state became non-finite"
        if not all(math.isfinite(q) for q in meas)
        else f"the state ran away (|u| + |v| + |r| >= {SPEED_LIMIT:g})"
    )
    cause = (
        "the initial velocity (initial.velocity) is beyond the limit"
        if t == 0.0
        else "controller gains, vehicle coefficients or the timestep outside the stable range"
    )
    return f"{what} at t = {t:.3f} s (u, v, r = {_fmt(u, v, r)}); likely cause: {cause}"
