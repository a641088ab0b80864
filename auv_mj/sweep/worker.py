"""One run, in a worker: a resolved scenario simulated into one row of plain values.

:func:`execute` is what the executors ship to local worker processes and Dask workers (by
its module path, ``auv_mj.sweep.worker.execute``); it writes no files. Each row carries
:func:`code_version`, so a resumed sweep can tell rows computed by other code.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import math
import os
import signal
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from auv_mj import textio
from auv_mj.errors import interruptible
from auv_mj.scenario import resolve

_RUN_LOCK = threading.Lock()  # Python-engine runs in one process go one at a time
_NO_LOCK = contextlib.nullcontext()


def _plain(value: Any) -> Any:
    """JSON-able Python values: numpy scalars unwrapped, NaN/inf as None."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def flatten(values: Mapping, prefix: str = "") -> dict[str, Any]:
    """``{"eta_e1": {"mean": 1}, "window": [0, 1]}`` -> ``{"eta_e1_mean": 1, "window_0": 0,
    "window_1": 1}``, every value plain (:func:`_plain`)."""
    flat = textio.flatten(values, "_", expand_lists=True)
    return {f"{prefix}{k}": _plain(v) for k, v in flat.items()}


def _extras(result) -> dict[str, Any]:
    """What the sweep adds to metrics.json: the largest unsaturated CT command |tau_c| (N,
    N m) over the logged samples, for the windup test of :class:`~auv_mj.sweep.spec.Outcome`."""
    columns = getattr(result, "columns", None) or {}
    out: dict[str, Any] = {"max_abs_tau_cu": None, "max_abs_tau_cr": None}
    for name in ("tau_cu", "tau_cr"):
        col = columns.get(name)
        if col is not None and len(col):
            out[f"max_abs_{name}"] = _plain(float(np.max(np.abs(col))))
    return out


_NOT_RESULTS = {"cli.py", "__main__.py", "hull.py"}  # top-level modules that compute no row


@functools.cache
def code_version() -> str:
    """A short hash of the code and model that compute a row: the ``auv_mj`` and
    ``controllers`` sources (but the CLI, this sweep package and the mesh generator) and the
    MJCF. Rows carry it, so a resumed sweep can tell rows computed by other code."""
    from auv_mj import controllers
    from auv_mj.paths import models_dir

    package = Path(__file__).resolve().parent  # auv_mj/sweep: plans, stores, reports
    top = package.parent  # auv_mj
    digest = hashlib.sha256()
    roots = (
        (top, "*.py"),
        (Path(controllers.__file__).resolve().parent, "*.py"),
        (models_dir(), "*.xml"),
    )
    for root, pattern in roots:
        for path in sorted(root.rglob(pattern)):
            if (path.name in _NOT_RESULTS and path.parent == top) or package in path.parents:
                continue
            digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:12]


def _partial_row(exc: Exception) -> dict[str, Any]:
    """The metrics of what was simulated before ``exc``, if it carries the partial result
    (as :class:`auv_mj.simulation.SimulationError` does); else nothing."""
    partial = getattr(exc, "result", None)
    if partial is None:
        return {}
    try:
        from auv_mj import outputs

        row = flatten(outputs.metrics(partial))
        row.update(_extras(partial))
    except Exception:
        return {}
    return row


def execute(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one resolved scenario (``task["scenario"]``), no outputs written; return its row
    as plain JSON-able values. Exceptions become ``status = "error"`` rows.

    Runs on the compiled loop share nothing, so threads run them at once; Python-engine runs
    in one process share MuJoCo's one control callback and go one at a time."""
    from auv_mj import outputs, simulation

    t0 = time.perf_counter()
    try:
        scenario = resolve(task["scenario"])
        lock = _RUN_LOCK if simulation.loop_engine(scenario) != "native" else _NO_LOCK
        with lock, interruptible():  # inline (--workers 0), a signal ends user code at once
            result = simulation.run(scenario)
        row = flatten(outputs.metrics(result))
        row.update(_extras(result))
        # the controller's own convergence measure (eta_e2 for CT's reference point)
        row["settling_time"] = row.get(scenario.controller_class.settling_metric)
    except Exception as exc:  # a run that raises is a result, not the end of the sweep
        row = _partial_row(exc)
        row.update(status="error", message=f"{type(exc).__name__}: {exc}")
    if row.get("wall_time") is None:
        row["wall_time"] = time.perf_counter() - t0
    row["run_id"] = task["run_id"]
    row["code_version"] = code_version()
    return row


def worker_init(parent: int) -> None:
    """Local worker processes leave SIGINT to the parent, which stops the sweep cleanly, and
    exit when the parent dies (a SIGKILLed sweep would otherwise leave them blocked forever
    on their task queue, whose write end they hold too)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="auv-mj-parent-watch", daemon=True).start()
