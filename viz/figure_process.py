"""A run's figures drawn in a process of their own, alongside the rest of the run.

``auv-mj run`` spends most of its time importing and drawing: matplotlib's import and the five
figures are about a third of the command on one core (docs/performance.md, "The whole
command"), while the simulation keeps the other core of a 2-core machine busy only in its
compiled loop. :class:`FigureProcess` starts a second interpreter (``python -m
auv_mj.viz.figure_process``) when the run starts; it imports matplotlib and
:mod:`auv_mj.viz.figures` while the run imports MuJoCo and numba and simulates, and draws the
figures from the series the run hands it when the simulation ends, while the run closes its
CSV and its recording. The figures are those :func:`auv_mj.viz.figures.run_figures` draws in
the run's own process, byte for byte (tests/test_figures.py): the same function on the same
arrays, with the same matplotlib. It costs about as much CPU as drawing here (one more
interpreter start), so it pays off only on a core nobody else needs:
:func:`auv_mj.runner.figures_alongside` decides (docs/performance.md has the measurements).

The two processes talk through the child's stdin and stdout in JSON and raw doubles (no
pickle): the run's ``info`` (its entries the figures read, the schema as its signals' and
panels' fields), then the series, a JSON header (the folder, the columns' names, the rows) and
one C-ordered float64 table, so the child draws exactly the parent's doubles. The answer is
JSON (the paths written and the warnings, or the error). The child ignores SIGINT (a Ctrl-C
reaches the whole process group; the run decides what an interruption means) and ends when
its stdin closes. Whatever goes wrong with the child (it could not start, it died,
the info holds what JSON cannot carry, e.g. an ocean current's velocity function, or
``run_figures`` raised there), :meth:`FigureProcess.finish` draws in the calling process
instead, so the outcome, an exception included, is the one of drawing there.
"""

from __future__ import annotations

import builtins
import dataclasses
import json
import os
import queue
import signal
import struct
import subprocess
import sys
import threading
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

import auv_mj
from auv_mj.signals import Panel, Schema, Signal

FIGURE_INFO = ("label", "tau_u_max", "tau_r_max", "l", "schema", "current")
"""The entries of a run's ``info`` that :func:`auv_mj.viz.figures.run_figures` reads."""

_HEADER = struct.Struct("<QQ")  # the lengths of the JSON text and of the raw data after it


def _send(stream, header: Mapping, data: bytes = b"") -> None:
    text = json.dumps(header).encode()
    stream.write(_HEADER.pack(len(text), len(data)) + text + data)
    stream.flush()


def _read(stream) -> tuple[dict, bytes] | EOFError:
    """The next message (its JSON header and its raw data), or an EOFError when the other
    side closed the pipe before sending it whole."""
    head = stream.read(_HEADER.size)
    if len(head) < _HEADER.size:
        return EOFError("the other process closed the pipe")
    n_text, n_data = _HEADER.unpack(head)
    text, data = stream.read(n_text), stream.read(n_data)
    if len(text) < n_text or len(data) < n_data:
        return EOFError("the other process closed the pipe mid-message")
    return json.loads(text), data


def encode_info(info: Mapping) -> dict | None:
    """The entries of ``info`` the figures read (:data:`FIGURE_INFO`) as JSON data, the schema
    as its signals' and panels' fields; None when one of them is something JSON cannot carry
    (an ocean current's velocity function)."""
    entries: dict[str, object] = {}
    for key in FIGURE_INFO:
        if key not in info:
            continue
        value = info[key]
        if key == "schema" and isinstance(value, Schema):
            value = {"signals": [dataclasses.asdict(g) for g in value.signals],
                     "panels": [dataclasses.asdict(p) for p in value.panels],
                     "environment": value.environment}  # fmt: skip
        elif not isinstance(value, str | int | float | None):
            return None
        entries[key] = value
    return {"info": entries}


def decode_info(header: Mapping) -> dict:
    """The ``info`` of :func:`encode_info`'s message."""
    info = dict(header["info"])
    if isinstance(info.get("schema"), Mapping):
        fields = info["schema"]
        info["schema"] = Schema(
            tuple(Signal(**g) for g in fields["signals"]),
            tuple(Panel(**p) for p in fields["panels"]),
            fields["environment"],
        )
    return info


def encode_series(series: Mapping, folder: Path) -> tuple[dict, bytes]:
    """The request to draw ``series`` into ``folder``: a JSON header (the folder, the columns'
    names, the rows) and the series as one C-ordered float64 table."""
    names = list(series)
    table = np.ascontiguousarray(np.column_stack([np.asarray(series[n], float) for n in names]))
    return {"folder": str(folder), "names": names, "rows": table.shape[0]}, table.tobytes()


def decode_series(header: Mapping, data: bytes) -> tuple[dict, Path]:
    """(series, folder) of :func:`encode_series`'s message: the very doubles sent."""
    names = header["names"]
    table = np.frombuffer(data, dtype=np.float64).reshape(header["rows"], len(names))
    return {n: table[:, i] for i, n in enumerate(names)}, Path(header["folder"])


def _package_root() -> str:
    """The folder holding the ``auv_mj`` package this process imported (the child must import
    the same one: a checkout's, not an installed copy)."""
    return str(Path(auv_mj.__file__).resolve().parents[1])


class FigureProcess:
    """A child interpreter that imports the figures' modules now and draws one run's figures
    later (:meth:`start`, then :meth:`finish`); :meth:`close` ends it unused. Starting it never
    fails: a child that could not start means drawing in this process."""

    def __init__(self) -> None:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (_package_root(), env.get("PYTHONPATH")) if p
        )
        try:
            self._proc: subprocess.Popen | None = subprocess.Popen(
                [sys.executable, "-m", "auv_mj.viz.figure_process"],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,  # its failures show as the drawing here
                env=env,
            )
        except OSError:
            self._proc = None
        self._request: tuple = ()
        self.started = False
        """True once :meth:`start` was called."""
        self.drawn_by = ""
        """Who drew the figures :meth:`finish` returned: "child" or "here"."""

    def start(self, series: Mapping, info: Mapping, folder: Path) -> None:
        """Hand the child ``run_figures(series, info, folder)``; :meth:`finish` waits for it.
        Nothing is drawn yet if the child cannot take it (:meth:`finish` draws here)."""
        self._request = (series, info, folder)
        self.started = True
        proc = self._proc
        if proc is None:
            return
        message = encode_info(info)
        if message is None:  # e.g. a current's velocity function
            self.close()
            return
        try:
            _send(proc.stdin, message)
            _send(proc.stdin, *encode_series(series, folder))
            proc.stdin.close()
        except OSError:  # the child died
            self.close()

    def finish(self) -> list[Path]:
        """The paths :func:`auv_mj.viz.figures.run_figures` wrote for the request of
        :meth:`start`, drawn by the child or, failing that, here; its warnings are issued
        here either way."""
        proc, self._proc = self._proc, None
        answer = None
        if proc is not None:
            try:
                message = _read(proc.stdout)
                answer = None if isinstance(message, EOFError) else message[0]
            except (OSError, ValueError):
                answer = None
            _end(proc)
        if not isinstance(answer, dict) or "paths" not in answer:
            self.drawn_by = "here"
            return _draw_here(*self._request)
        self.drawn_by = "child"
        for category, text in answer["warnings"]:
            warnings.warn(text, _category(category), stacklevel=2)
        return [Path(p) for p in answer["paths"]]

    def close(self) -> None:
        """End the child if :meth:`finish` did not (the run stopped before its figures): it
        has written nothing, so it is killed rather than waited for."""
        proc, self._proc = self._proc, None
        if proc is not None:
            proc.kill()
            _end(proc)


def _end(proc: subprocess.Popen) -> None:
    """Close the child's pipes and wait for it (it ends on its stdin's end)."""
    for stream in (proc.stdin, proc.stdout):
        try:
            stream.close()
        except OSError:
            pass
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:  # pragma: no cover - a child stuck in drawing
        proc.kill()
        proc.wait()


def _draw_here(series: Mapping, info: Mapping, folder: Path) -> list[Path]:
    from auv_mj.viz.figures import run_figures  # matplotlib: imported here only when needed

    return run_figures(series, info, folder)


def _category(name: str) -> type[Warning]:
    """The built-in warning class ``name`` (UserWarning for any other)."""
    cls = getattr(builtins, name, None)
    return cls if isinstance(cls, type) and issubclass(cls, Warning) else UserWarning


def main() -> int:
    """The child: import the figures' modules, wait for the run's info and series, draw,
    answer."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # the messages are read as they come (a run that ends before this import is done must not
    # wait on a full pipe), and decoded once the figures' modules are imported
    messages: queue.Queue = queue.Queue()

    def read() -> None:
        for _ in range(2):
            message = _read(sys.stdin.buffer)
            messages.put(message)
            if isinstance(message, EOFError):
                return

    threading.Thread(target=read, daemon=True).start()
    from auv_mj.viz import figures  # the point of this process: matplotlib, imported early

    first = messages.get()
    if isinstance(first, EOFError):
        return 0  # the run ended before its figures
    info = decode_info(first[0])
    second = messages.get()
    if isinstance(second, EOFError):
        return 0
    series, folder = decode_series(*second)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            paths = figures.run_figures(series, info, folder)
        except Exception as exc:
            _send(sys.stdout.buffer, {"error": f"{type(exc).__name__}: {exc}"})
            return 1
    caught_ = [[w.category.__name__, str(w.message)] for w in caught]
    _send(sys.stdout.buffer, {"paths": [str(p) for p in paths], "warnings": caught_})
    return 0


if __name__ == "__main__":
    status = main()
    # every PNG is written and closed, the answer sent and flushed: the interpreter's teardown
    # of matplotlib and numpy (0.3 to 0.4 s, which the run waits for) is skipped
    sys.stdout.flush()
    os._exit(status)
