"""The closed loop: a controller from ``controllers/`` driving the MuJoCo plant, every step.

At every physics step k (time t = k dt): measure the plant state, sample the desired
trajectory, latch the disturbance noise (and hold an ocean current's field), call the
controller's ``step`` (its own states, xi and tau_c for CT, advance by forward Euler over the
step with the measurement held, as :mod:`controllers.ct` documents), apply the command (held
over the step, clamped if the scenario's actuators clamp), log every ``log_every``-th step,
then ``mj_step``. The disturbance of eq. (40) itself is evaluated inside the hydrodynamics
callback at every integrator stage.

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
POLL_STEPS = 100  # the Python loop polls stop() at least every this many steps (about 2 ms)
NATIVE_POLL_STEPS = 2000  # and the compiled loop (about 3 ms: each return waits for the GIL)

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


class _Blocks:
    """The logged rows of one run: the block buffer being filled, the reductions of every
    full block (the metrics' :class:`MetricsAccumulator`), the sink, and every row if kept."""

    def __init__(self, names, sink, keep: bool, estimates) -> None:
        self.names, self.width, self.sink = names, len(names), sink
        self.summary = MetricsAccumulator(estimates)
        self.kept: list[np.ndarray] | None = [] if keep else None
        self.buf = np.empty((BLOCK_ROWS, self.width))
        self.rows = 0  # rows filled in buf

    def add(self, row) -> None:
        """One logged row (the Python loop's); a full buffer goes out at once."""
        self.buf[self.rows] = row
        self.rows += 1
        if self.rows == BLOCK_ROWS:
            self.flush()

    def flush(self) -> None:
        """Hand the filled rows of ``buf`` to the reductions and the sink; start a new buffer."""
        if self.rows == 0:
            return
        full = self.buf[: self.rows]
        self.buf, self.rows = np.empty((BLOCK_ROWS, self.width)), 0
        block = {name: full[:, i] for i, name in enumerate(self.names)}
        self.summary(block)
        if self.kept is not None:
            self.kept.append(full)
        if self.sink is not None:
            try:
                self.sink(block)
            except Exception as exc:
                t0 = float(full[0, 0])
                raise OutputError(
                    f"writing the outputs failed (block from t = {t0:.3f} s): "
                    f"{type(exc).__name__}: {exc}"
                ) from exc

    def columns(self) -> dict[str, np.ndarray] | None:
        """Every kept row by column, or None when the rows were only streamed."""
        if self.kept is None:
            return None
        table = np.concatenate(self.kept) if self.kept else np.empty((0, self.width))
        return {name: table[:, i] for i, name in enumerate(self.names)}


class _Progress:
    """Where a run is and how it ends: the step k and its time t (what a failure quotes),
    the status and its message, the per-step metrics."""

    def __init__(self) -> None:
        self.k, self.t = 0, 0.0
        self.status, self.message = "ok", ""
        self.acc = StepMetrics()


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
    every 2 % of the run; ``stop()`` is polled at least every :data:`POLL_STEPS` steps
    (:data:`NATIVE_POLL_STEPS` on the compiled loop: a few ms of wall time either way) and ends
    the run early (status ``interrupted``) when it returns True. The run also stops, status
    ``diverged``, when the state becomes non-finite or a speed exceeds :data:`SPEED_LIMIT`,
    when the command becomes non-finite or exceeds :data:`INPUT_LIMIT`, or when MuJoCo flags
    the acceleration as unstable. ``keep_columns`` (default: only when there is no sink)
    keeps every sample in :attr:`RunResult.columns`; otherwise it is None and memory stays
    bounded whatever ``t_end``.

    Raises :class:`SimulationError` (with the partial result) when the simulation itself
    raises, :class:`OutputError` when ``sink`` does; the MuJoCo callback is removed either way.
    """
    parts = components(scenario, plant)
    plant, controller = parts[0], parts[4]
    keep = sink is None if keep_columns is None else keep_columns
    blocks = _Blocks(schema_for(scenario).names, sink, keep, controller.estimates)
    loop = _Progress()
    wall0 = time.perf_counter()
    compiled, reason = compiled_loop(scenario, parts, blocks.buf)
    engines = ("native" if compiled is not None else "python", plant.hydro_engine)

    def result() -> RunResult:
        dt = scenario.timestep
        return RunResult(
            scenario=scenario, columns=blocks.columns(), steps=loop.k, status=loop.status,
            message=loop.message, wall_time=time.perf_counter() - wall0,
            limit_time=(loop.acc.over_u * dt, loop.acc.over_r * dt),
            total_variation=(loop.acc.tv_u, loop.acc.tv_r), summary=blocks.summary,
            engine=engines, engine_reason=reason,
        )  # fmt: skip

    # MuJoCo's own warnings (printed to stdout and appended to MUJOCO_LOG.TXT in the working
    # folder by default) are collected instead, and the first is quoted if the run diverges
    with _warnings_collected() as mj_warnings:
        try:
            with plant:
                if compiled is not None:
                    _compiled_steps(scenario, compiled, controller, blocks, loop, mj_warnings,
                                    progress, stop)  # fmt: skip
                else:  # the Python loop: the reference, and any component
                    _python_steps(scenario, parts, blocks, loop, mj_warnings, progress, stop)
        except OutputError:
            raise
        except KeyboardInterrupt as exc:  # a signal's GRACE timer (auv_mj.errors), or user code
            if stop is None:
                raise
            if not stop():
                loop.status = "error"
                loop.message = f"simulation failed at t = {loop.t:.3f} s: {describe(exc, __file__)}"
                blocks.flush()
                raise SimulationError(loop.message, result()) from exc
            loop.status, loop.message = "interrupted", f"interrupted at t = {loop.t:.3f} s"
        except (Exception, SystemExit) as exc:  # SystemExit: user code must not end the program
            loop.status = "error"
            detail = str(exc) if isinstance(exc, CallbackError) else describe(exc, __file__)
            loop.message = f"simulation failed at t = {loop.t:.3f} s: {detail}"
            blocks.flush()  # what was simulated up to the failure
            raise SimulationError(loop.message, result()) from exc
    blocks.flush()
    return result()


def _polling(scenario: Scenario, poll_steps: int = POLL_STEPS) -> tuple[int, int]:
    """(report_every, poll_every): the steps between progress reports (about 2 % of the run)
    and between polls of stop()."""
    report_every = max(1, round(scenario.t_end / scenario.timestep) // 50)
    return report_every, min(report_every, poll_steps)


def _diverged(loop: _Progress, meas, reset: bool, mj_warnings: list[str]) -> None:
    loop.status = "diverged"
    loop.message = _divergence_message(loop.t, meas, reset)
    if reset and mj_warnings:
        loop.message += f" (MuJoCo: {' '.join(mj_warnings[0].split())})"


def _compiled_steps(scenario, compiled, controller, blocks, loop, mj_warnings, progress, stop):
    """The compiled loop: the driver steps between return points (a full block, a poll
    point, the end, a divergence) and this acts on each, as the Python loop does."""
    dt = scenario.timestep
    report_every, poll_every = _polling(scenario, NATIVE_POLL_STEPS)
    step_first, next_report = False, 0
    polled = stop is not None or progress is not None
    while True:
        start = blocks.rows
        loop.k, blocks.rows, code = compiled.advance(
            step_first, loop.k, blocks.buf, blocks.rows, poll_every, polled
        )
        compiled.finish(blocks.buf, start, blocks.rows)
        step_first = True
        loop.t = loop.k * dt
        if code == FULL:
            blocks.flush()
        elif code in (DIVERGED, RESET):
            _diverged(loop, tuple(compiled.out[:6].tolist()), code == RESET, mj_warnings)
            break
        elif code == RUNAWAY:
            loop.status = "diverged"
            loop.message = _runaway_message(loop.t, *compiled.out[:2].tolist())
            break
        elif code == BAD_INPUT:  # the 6-DOF plant refuses it
            raise compiled.input_error()
        elif code == BAD_LOG:
            raise ValueError(
                f"{type(controller).__name__}.log returned other than the "
                f"{blocks.width - len(LOOP_SIGNALS)} values its signals declare"
            )
        if code == DONE:
            break
        if progress is not None and loop.k >= next_report:
            progress(loop.t)
            # the next 2 % mark (a return point is up to NATIVE_POLL_STEPS past a mark)
            next_report = (loop.k // report_every + 1) * report_every
        if stop is not None and loop.k % poll_every == 0 and stop():
            loop.status, loop.message = "interrupted", f"interrupted at t = {loop.t:.3f} s"
            break
    loop.acc = compiled.args["acc"]


def _python_steps(scenario, parts, blocks, loop, mj_warnings, progress, stop):
    """The Python loop (see the module docstring): every step in plain Python."""
    plant, disturbance, field, trajectory, controller, params = parts
    dt, log_every = scenario.timestep, scenario.log_every
    n_steps = round(scenario.t_end / dt)
    limits, caps = scenario.input_limits, scenario.tau_max
    report_every, poll_every = _polling(scenario)
    step_controller = controller.step
    cstate = controller.initial_state(params)
    row_of = _row_maker(scenario, parts)
    model, data, mj_step = plant.model, plant.data, mujoco.mj_step
    # MuJoCo resets the state to the model's rest pose when it finds a position or an
    # acceleration "Nan, Inf or huge" (a warning, no error): its warning counters tell
    bad_pos = data.warning[int(mujoco.mjtWarning.mjWARN_BADQPOS)]
    bad_acc = data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)]
    warned = bad_pos.number + bad_acc.number
    acc = loop.acc
    for k in range(n_steps):
        t = k * dt
        loop.k, loop.t = k, t
        meas = plant.state
        u, v, r = meas[3], meas[4], meas[5]
        reset = bad_pos.number + bad_acc.number != warned
        if not state_ok(u, v, r) or reset:
            _diverged(loop, meas, reset, mj_warnings)
            break
        ref = trajectory.sample(t)
        disturbance.hold(t)
        if field is not None:
            field.hold(t)
        command, cstate, info = step_controller(meas, ref, cstate, params, dt)
        tau_u, tau_r = command
        tau_u, tau_r = clamp(tau_u, tau_r, limits)
        if not command_ok(tau_u, tau_r):
            loop.status = "diverged"
            loop.message = _runaway_message(t, tau_u, tau_r)
            break
        plant.set_input(tau_u, tau_r)
        acc = loop.acc = accumulate(acc, tau_u, tau_r, caps)
        if k % log_every == 0:
            blocks.add(row_of(t, meas, ref, tau_u, tau_r, info))
        if progress is not None and k % report_every == 0:
            progress(t)
        if stop is not None and k % poll_every == 0 and stop():
            loop.status, loop.message = "interrupted", f"interrupted at t = {t:.3f} s"
            break
        mj_step(model, data)
    else:
        loop.k = n_steps


def _row_maker(scenario, parts):
    """``row(t, meas, ref, tau_u, tau_r, info)``: one logged row of the Python loop, the
    schema's columns in order (the loop's with the true disturbance of eq. (40) at the
    measured velocity, the controller's, the 6-DOF view's, the current's)."""
    plant, disturbance, field, _, controller, params = parts
    view_row = plant.log_row if scenario.six_dof is not None else None
    vehicle = plant.params
    ell = controller.reference_offset(params)  # the reference point of eq. (6)
    log_controller = controller.log

    def row(t, meas, ref, tau_u, tau_r, info) -> list[float]:
        tau_d = disturbance(t, (meas[3], meas[4], meas[5]))
        values = list(loop_row(t, meas, ref, ell, tau_u, tau_r, tau_d))
        if field is None:
            values += log_controller(info, params, LogContext(t, meas, ref, tau_d, vehicle))
            if view_row is not None:
                values += view_row()
            return values
        # the current acts as the body-frame force tau_c on top: the DO estimates the total
        total, logged = current_columns(field.sample(t, meas[0], meas[1]), meas, tau_d, vehicle)
        values += log_controller(info, params, LogContext(t, meas, ref, total, vehicle))
        if view_row is not None:
            values += view_row()
        values += logged
        return values

    return row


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
