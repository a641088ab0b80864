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
import sys
import uuid
from pathlib import Path

from auv_mj.errors import final_write, interruptible, warnings_as_lines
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
    scenario, out: Path, *, record: bool, quiet: bool, stop=None, own: Owned | None = None
) -> dict:
    """Run ``scenario`` writing every output into ``out``; returns its metrics.

    The samples stream to the CSV, the recording, the metrics' reduction and the figures'
    decimation (:mod:`auv_mj.outputs`): memory does not grow with ``t_end``. Then the
    figures, the recording's end, and ``metrics.json`` last, only when everything else is
    written. A run that diverges, is interrupted or fails inside the simulation still finishes
    every file, with that status; ``stop()`` true after the simulation ended (a signal while
    the outputs are written) skips what is not written yet and gives status ``interrupted``.
    Any other failure (a sink raising, e.g. a full disk) propagates, leaving the files being
    written as ``*.partial`` and no ``metrics.json``. ``own`` (:mod:`auv_mj.outdir`) records
    every file written, for the folder's manifest.
    """
    from auv_mj import outputs
    from auv_mj.simulation import SimulationError, expected_rows, run, schema_for

    stop = stop or (lambda: False)
    note = own.add if own is not None else (lambda *paths: None)
    if own is not None:  # what a write killed at any moment may leave behind
        own.plan(*(out / n for n in RUN_OUTPUTS if record or n != "recording.rrd"))
    outputs.write_atomic(out / "scenario.toml", scenario.to_toml())
    note(out / "scenario.toml")
    names = schema_for(scenario).names
    csv = outputs.CsvStream(out / "timeseries.csv", names)
    figure_series = outputs.FigureSeries(names, expected_rows(scenario))
    sinks = [csv, figure_series]
    recorder = None
    rrd = out / "recording.rrd"
    rrd_partial = partial_path(rrd)
    info = run_info(scenario)
    try:
        if record:
            from auv_mj.viz.recording import RunRecorder

            recorder = RunRecorder(
                reserve(rrd_partial), info, recording_id=recording_id(scenario.to_toml())
            )
            recorder.set_scenario(scenario.to_toml())
            sinks.append(recorder.log_block)

        def sink(block):
            for s in sinks:
                s(block)

        try:
            with interruptible():  # user code runs in the loop: a signal ends it within a second
                result = run(
                    scenario, sink=sink, progress=progress_printer(scenario.t_end, quiet),
                    stop=stop,
                )  # fmt: skip
        except SimulationError as exc:  # keep what was simulated, status "error"
            result = exc.result
        except KeyboardInterrupt:  # while the run was being set up (compiling, loading)
            if not stop():
                raise
            result = interrupted_at_start(scenario)
        csv.close()
        note(out / "timeseries.csv")
        late = stop() and result.status == "ok"  # a signal after the simulation ended
        if late:
            result = dataclasses.replace(
                result,
                status="interrupted",
                message="interrupted after the simulation had finished: figures not written",
            )
        else:
            from auv_mj.viz.figures import run_figures

            figures = fresh_dir(out / "figures.partial")
            with warnings_as_lines():
                run_figures(figure_series.series(), info, figures)
            note(*publish_dir(figures, out / "figures"))
            if stop() and result.status == "ok":
                result = dataclasses.replace(
                    result,
                    status="interrupted",
                    message="interrupted while the figures were written, after the simulation "
                    "had finished (every output is complete)",
                )
        values = outputs.metrics(result)
        if recorder is not None:
            recorder.finish(outputs.without_timing(values), status=result.status)
            os.replace(rrd_partial, rrd)
            note(rrd)
    except BaseException as exc:
        csv.abort()
        if recorder is not None:  # close the .partial recording cleanly if it still can
            with contextlib.suppress(Exception):
                recorder.finish(None, status=f"error: {type(exc).__name__}: {exc}")
        if isinstance(exc, Exception) and _disk_full(out):
            # a writer that reports a full disk in its own words (Rerun's file sink says only
            # that its thread stopped): say what happened
            raise OSError(errno.ENOSPC, f"No space left on device for {out}") from exc
        raise
    with final_write():  # last: the run's outputs are complete, and say how it ended
        outputs.write_metrics(out / "metrics.json", values)
    note(out / "metrics.json")
    return values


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
