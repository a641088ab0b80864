"""From a resolved scenario to a finished run folder: the pipeline ``auv-mj run``, ``compare``,
the sweeps and the benchmark all call.

:func:`simulate_into` streams one run's samples to the CSV, the recording, the metrics'
reduction and the figures' decimation (:mod:`auv_mj.outputs`), so memory does not grow with
``t_end``, then writes ``metrics.json`` and the figures. Every file is written under a
temporary name and renamed when complete.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import os
import queue
import shutil
import sys
import threading
import uuid
from pathlib import Path

from auv_mj.errors import InputError, final_write, interruptible, warnings_as_lines
from auv_mj.outdir import Owned
from auv_mj.textio import fresh_dir, partial_path, reserve

RUN_OUTPUTS = ("scenario.toml", "timeseries.csv", "figures", "metrics.json", "recording.rrd")
"""What :func:`simulate_into` writes into a run folder (``recording.rrd`` when recording)."""


def publish_dir(tmp: Path, final: Path) -> list[Path]:
    """Move the finished folder ``tmp`` to ``final`` (file by file if ``final`` exists, so a
    user's own files there stay); returns the paths now in ``final`` that came from ``tmp``."""
    names = sorted(p.name for p in tmp.iterdir())
    if not final.exists():
        os.replace(tmp, final)
    else:
        for name in names:
            os.replace(tmp / name, final / name)
        tmp.rmdir()
    return [final / name for name in names]


def run_info(scenario) -> dict:
    """What the figures and the recording need to know about a run: its label, the
    controller's name, the actuator limits, the reference-point offset l of eq. (6) when the
    controller steers a point ahead of the hull, the signal schema (``schema``, an
    :class:`auv_mj.signals.Schema`: where each logged column is plotted) and the vehicle's
    hull mesh (``hull_mesh``, a path or None)."""
    from auv_mj.simulation import schema_for

    u_max, r_max = scenario.tau_max
    name = scenario.controller_name
    info = {
        "label": f"{scenario.name} ({name.upper()})",
        "controller": name,
        "tau_u_max": u_max,
        "tau_r_max": r_max,
    }
    offset = scenario.controller().reference_offset(scenario.controller_params())
    if offset > 0:
        info["l"] = offset
    info["schema"] = schema_for(scenario)  # with the current's signals when there is one
    field = scenario.current_field()
    if field is not None:  # drawn by the figures and the recording (not the paper)
        info["current"] = {"label": field.label, "spatial": field.spatial,
                           "velocity": field.velocity}  # fmt: skip
    info["hull_mesh"] = scenario.vehicle_model.hull_mesh  # None: the recording shows a marker
    return info


def progress_printer(total: float, quiet: bool):
    if quiet:
        return None
    state = {"last": -1}

    def progress(t: float) -> None:
        pct = int(100 * t / total)
        if pct // 10 != state["last"] // 10:
            state["last"] = pct
            print(f"  {pct:3d}%  t = {t:7.1f} / {total:.1f} s", file=sys.stderr, flush=True)

    return progress


def simulate_into(
    scenario, out: Path, *, record: bool, quiet: bool, stop=None, own: Owned | None = None,
    alongside: bool | None = None,
) -> dict:  # fmt: skip
    """Run ``scenario`` writing every output into ``out``; returns its metrics.

    The samples stream to the CSV, the recording, the metrics' reduction and the figures'
    decimation (:mod:`auv_mj.outputs`): memory does not grow with ``t_end``. The CSV and the
    recording are written on a thread of their own (:class:`RunSinks`) while the compiled loop
    steps without the GIL; the figures are drawn by a child process started now
    (:class:`auv_mj.viz.figure_process.FigureProcess`) when ``alongside`` (default:
    :func:`figures_alongside`), else here. Then the recording's end, and ``metrics.json``
    last, only when everything else is written. A run that diverges, is interrupted or fails
    inside the simulation still finishes every file, with that status; ``stop()`` true after
    the simulation ended (a signal while the outputs are written) skips what is not written
    yet and gives status ``interrupted``. Any other failure (a sink raising, e.g. a full disk)
    propagates, leaving the files being written as ``*.partial`` and no ``metrics.json``.
    ``own`` (:mod:`auv_mj.outdir`) records every file written, for the folder's manifest.
    """
    # numpy's modules, deferred as the CLI's other imports: `auv-mj --version` needs none
    from auv_mj import outputs
    from auv_mj.viz.figure_process import FigureProcess

    stop = stop or (lambda: False)
    note = own.add if own is not None else (lambda *paths: None)
    if own is not None:  # what a write killed at any moment may leave behind
        own.plan(*(out / n for n in RUN_OUTPUTS if record or n != "recording.rrd"))
    if alongside is None:
        alongside = figures_alongside()
    drawer = FigureProcess() if alongside else None
    try:
        values = _write_outputs(scenario, out, record, quiet, stop, note, drawer)
    finally:
        if drawer is not None:
            drawer.close()
    with final_write():  # last: the run's outputs are complete, and say how it ended
        outputs.write_metrics(out / "metrics.json", values)
    note(out / "metrics.json")
    return values


FIGURES_ENV = "AUV_MJ_FIGURES"
FIGURES_CHOICES = ("auto", "alongside", "here")


def figures_alongside() -> bool:
    """Whether a run's figures are drawn by a child process (:envvar:`AUV_MJ_FIGURES`:
    ``alongside``, ``here``, or ``auto``, the default): ``auto`` draws alongside when this
    process has not imported matplotlib (the child takes its import, about 0.4 s, off the
    run's path; a process that has it draws here) and a core is free on average (the
    1-minute load average below the cores this process may use: the child costs about 0.5 s
    more CPU, which pays off only on a core nobody else needs; at a load of 1 to 1.3 on 2
    cores it saved 0.8 s, at 5 to 7 it cost 1.6 to 2.2 s; docs/performance.md). An
    InputError for another value."""
    mode = os.environ.get(FIGURES_ENV, "auto").strip().lower() or "auto"
    if mode not in FIGURES_CHOICES:
        raise InputError(f"{FIGURES_ENV}={mode!r}: must be one of {', '.join(FIGURES_CHOICES)}")
    if mode != "auto":
        return mode == "alongside"
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return "matplotlib" not in sys.modules and os.getloadavg()[0] < (cores or 1)


def _write_outputs(scenario, out: Path, record: bool, quiet: bool, stop, note, drawer) -> dict:
    """Every output of :func:`simulate_into` but ``metrics.json``; returns the metrics. The
    child ``drawer`` (None: draw here) draws while the CSV and the recording are finished."""
    from auv_mj import outputs

    outputs.write_atomic(out / "scenario.toml", scenario.to_toml())
    note(out / "scenario.toml")
    info = run_info(scenario)
    sinks = RunSinks(scenario, out, info if record else None)
    started = False  # the child drawing the figures, into figures.partial
    try:
        result = _simulate(scenario, sinks, quiet, stop)
        late = stop() and result.status == "ok"  # a signal after the simulation ended
        if drawer is not None and not late and sinks.failure is None:
            drawer.start(sinks.figure_series.series(), info, fresh_dir(out / "figures.partial"))
            started = True
        sinks.close()
        note(out / "timeseries.csv")
        if late:
            result = dataclasses.replace(
                result,
                status="interrupted",
                message="interrupted after the simulation had finished: figures not written",
            )
        else:
            result = _figures(result, sinks.figure_series, info, out, stop, note, drawer)
        values = outputs.metrics(result)
        if sinks.finish_recording(outputs.without_timing(values), result.status):
            note(out / "recording.rrd")
    except BaseException as exc:
        # before the abandoned figures free their space
        full = isinstance(exc, Exception) and _disk_full(out)
        sinks.abort(exc)
        if started:  # outputs failed: the figures are abandoned, as if never started
            drawer.close()
            shutil.rmtree(out / "figures.partial", ignore_errors=True)
        if full:
            # a writer that reports a full disk in its own words (Rerun's file sink says only
            # that its thread stopped): say what happened
            raise OSError(errno.ENOSPC, f"No space left on device for {out}") from exc
        raise
    return values


def _simulate(scenario, sinks: RunSinks, quiet: bool, stop):
    """The run's :class:`auv_mj.simulation.RunResult`, its blocks handed to ``sinks``; a
    failure inside the simulation keeps what was simulated (status ``error``), a signal
    while the run is set up gives an empty run (status ``interrupted``)."""
    from auv_mj.simulation import SimulationError, run

    try:
        with interruptible(), prompt_handover():  # a signal ends it within a second
            return run(
                scenario, sink=sinks, progress=progress_printer(scenario.t_end, quiet), stop=stop
            )
    except SimulationError as exc:  # keep what was simulated, status "error"
        return exc.result
    except KeyboardInterrupt:  # while the run was being set up (compiling, loading)
        if not stop():
            raise
        return interrupted_at_start(scenario)


def _figures(result, figure_series, info, out: Path, stop, note, drawer):
    """The run's figures, in ``out/figures.partial`` then ``out/figures``: those ``drawer``
    (a :class:`~auv_mj.viz.figure_process.FigureProcess`) was started on, or drawn here
    when it is None. Returns ``result``, marked ``interrupted`` if a signal came while they
    were drawn."""
    with warnings_as_lines():
        if drawer is None or not drawer.started:
            from auv_mj.viz.figures import run_figures  # matplotlib: only when drawn here

            run_figures(figure_series.series(), info, fresh_dir(out / "figures.partial"))
        else:
            drawer.finish()
    note(*publish_dir(out / "figures.partial", out / "figures"))
    if stop() and result.status == "ok":
        return dataclasses.replace(
            result,
            status="interrupted",
            message="interrupted while the figures were written, after the simulation "
            "had finished (every output is complete)",
        )
    return result


class RunSinks:
    """The streamed outputs of one run, as :func:`auv_mj.simulation.run`'s ``sink``:
    ``timeseries.csv`` and (given ``info``) ``recording.rrd``, written in block order on a
    thread of their own, and the figures' series, kept on the caller's thread.

    The compiled loop releases the GIL while it steps, so the CSV's text is made while the
    next block is simulated. The recording holds its blocks until :meth:`close` (the loop has
    ended) or until more than :data:`HELD_BLOCKS` wait, and only then is its recorder made
    and Rerun imported (each later block is then recorded as it comes): that import holds the
    GIL for about 0.5 s, which made before the run delayed the loop's start, and made during
    it delayed the loop's returns from compiled code (Case 1's ``wall_time`` 1.07 s instead of
    0.65 s); made after the loop it overlaps the figures, drawn by then in their own process
    (docs/performance.md, "The whole command").
    A write that fails (the recorder's making included) is raised by the next block handed
    over (the simulation then stops with an :class:`auv_mj.simulation.OutputError`) or by
    :meth:`close`; nothing is written after it. At most :data:`QUEUED_BLOCKS` blocks wait to
    be written and :data:`HELD_BLOCKS` for the recording, so memory stays bounded.
    """

    def __init__(self, scenario, out: Path, info: dict | None):
        from auv_mj import outputs
        from auv_mj.simulation import expected_rows, schema_for

        names = schema_for(scenario).names
        self.csv = outputs.CsvStream(out / "timeseries.csv", names)
        self.figure_series = outputs.FigureSeries(names, expected_rows(scenario))
        self.recorder = None
        self._rrd = out / "recording.rrd"
        self._queue: queue.Queue = queue.Queue(maxsize=QUEUED_BLOCKS)
        self._error: BaseException | None = None
        self._recording = None
        if info is not None:
            self._recording = (reserve(partial_path(self._rrd)), info, scenario.to_toml())
        self._thread = threading.Thread(target=self._write, name="auv-mj outputs", daemon=True)
        self._thread.start()

    @property
    def failure(self) -> BaseException | None:
        """The failure of a write so far, if one failed."""
        return self._error

    def __call__(self, block) -> None:
        if self._error is not None:
            raise self._error
        self.figure_series(block)
        self._queue.put(block)

    def _write(self) -> None:
        held: list = []  # blocks for the recording, until its recorder is made
        while (block := self._queue.get()) is not _END:
            if self._error is None:
                try:
                    self.csv(block)
                    if self._recording is not None:
                        held.append(block)
                        if self.recorder is not None or len(held) > HELD_BLOCKS:
                            self._record(held)  # once made, each block as it comes
                except BaseException as exc:  # raised on the run's thread
                    self._error = exc
        if self._error is None and self._recording is not None:
            try:
                self._record(held)
            except BaseException as exc:  # raised by close
                self._error = exc

    def _record(self, held: list) -> None:
        """The recorder made if it is not yet (Rerun imported), ``held``'s blocks logged."""
        if self.recorder is None:
            self.recorder = _recorder(*self._recording)
        for block in held:
            self.recorder.log_block(block)
        held.clear()

    def _join(self) -> None:
        if self._thread.is_alive():
            self._queue.put(_END)
            self._thread.join()

    def close(self) -> None:
        """Every block written, the CSV renamed into place; raises a write's failure."""
        self._join()
        if self._error is not None:
            raise self._error
        self.csv.close()

    def finish_recording(self, metrics: dict, status: str) -> bool:
        """End the recording with the run's ``metrics`` and ``status`` and rename it into
        place; False when the run records nothing."""
        if self.recorder is None:
            return False
        self.recorder.finish(metrics, status=status)
        os.replace(partial_path(self._rrd), self._rrd)
        return True

    def abort(self, exc: BaseException) -> None:
        """After a failure: the writes stopped, the files left as ``*.partial``, the
        recording closed cleanly if it still can be."""
        self._join()
        self.csv.abort()
        if self.recorder is not None:
            with contextlib.suppress(Exception):
                self.recorder.finish(None, status=f"error: {type(exc).__name__}: {exc}")


def _recorder(path: Path, info: dict, toml: str):
    """A run's :class:`auv_mj.viz.recording.RunRecorder` into ``path``, its scenario set."""
    from auv_mj.viz.recording import RunRecorder  # deferred: Rerun, 0.4 s to import

    recorder = RunRecorder(path, info, recording_id=recording_id(toml))
    recorder.set_scenario(toml)
    return recorder


HANDOVER_INTERVAL = 1e-4
"""The interpreter's switch interval (s) while a run's loop steps beside its writing thread."""
_handover = {"depth": 0, "saved": 0.0}
_handover_lock = threading.Lock()


@contextlib.contextmanager
def prompt_handover():
    """Python's switch interval at :data:`HANDOVER_INTERVAL` inside the block (the runs on
    this process's threads counted; the old value back when the last one ends). The compiled
    loop returns to Python at every block and poll point, and each return waits for the GIL
    that the writing thread holds while it makes the CSV's text: up to the default interval,
    5 ms, about 70 times in Case 1 (its ``wall_time`` 0.42 s against 0.28 s at 0.1 ms,
    docs/performance.md)."""
    with _handover_lock:
        if _handover["depth"] == 0:
            _handover["saved"] = sys.getswitchinterval()
            sys.setswitchinterval(HANDOVER_INTERVAL)
        _handover["depth"] += 1
    try:
        yield
    finally:
        with _handover_lock:
            _handover["depth"] -= 1
            if _handover["depth"] == 0:
                sys.setswitchinterval(_handover["saved"])


QUEUED_BLOCKS = 4
"""Blocks handed over and not yet written, at most (each ``BLOCK_ROWS`` rows)."""
HELD_BLOCKS = 16
"""Blocks the recording holds, at most, before its recorder is made (Rerun imported)."""
_END = object()  # the end of the blocks, for the writing thread


def recording_id(scenario_toml: str) -> str:
    """The Rerun recording id of a run: a UUID (version 5) of its resolved scenario, so the
    same scenario writes a recording with the same id."""
    return str(uuid.uuid5(uuid.NAMESPACE_URL, "auv-mj:" + scenario_toml))


def interrupted_at_start(scenario):
    """The result of a run interrupted before its first step (a signal while the run was set
    up): no samples, status ``interrupted``."""
    from auv_mj.outputs import MetricsAccumulator
    from auv_mj.simulation import RunResult

    return RunResult(
        scenario=scenario, columns=None, steps=0, status="interrupted",
        message="interrupted at t = 0.000 s, while the run was set up",
        summary=MetricsAccumulator(scenario.controller_class.estimates),
    )  # fmt: skip


def _disk_full(folder: Path, margin: int = 64 * 1024) -> bool:
    """True if the file system of ``folder`` has (almost) no space left for us."""
    try:
        st = os.statvfs(folder)
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < margin
