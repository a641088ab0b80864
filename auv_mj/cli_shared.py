"""What every ``auv-mj`` subcommand shares: the program's name and its one error prefix, the
argument parser, the flags that mean the same everywhere, and text columns for the listings.

- :func:`end_program` ends the program without the interpreter's teardown once the command
  is done; :func:`without_rendering` keeps MuJoCo's OpenGL platform out of it.
- Errors, argparse's included, read ``auv-mj: error: ...`` whichever subcommand raised them
  (:class:`Parser`; :func:`auv_mj.errors.guarded` is called with :data:`PROG`).
- ``--out DIR``, ``--force`` and ``--quiet`` (:func:`add_output_flags`) and ``--engine
  python|native`` (:func:`add_engine_flag`) have one spelling and one meaning in ``run``,
  ``compare``, ``manoeuvre`` and (``--out``, ``--force``, ``--quiet``) ``sweep``. For ``run``
  and ``compare``, ``--engine X`` is ``--set simulation.engine=X`` (:func:`engine_override`),
  which keeps working.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import os
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from auv_mj.errors import EXIT_INPUT, InputError, exit_program, one_line
from auv_mj.integrators import ENGINES

PROG = "auv-mj"
ENGINE_KEY = "simulation.engine"


class Parser(argparse.ArgumentParser):
    """argparse with the program's error line: the usage, then ``auv-mj: error: ...`` (exit
    status 2), for the subcommands' parsers too."""

    def error(self, message: str) -> NoReturn:
        self.print_usage(sys.stderr)
        one_line(PROG, message)
        raise SystemExit(EXIT_INPUT)


FORCE_HELP = (
    "write into a folder another command (or no auv-mj) wrote, first deleting the outputs its "
    "manifest lists (other files are kept); a rerun of the same command replaces its own "
    "outputs without it"
)


def add_output_flags(
    parser: argparse.ArgumentParser, default_out: str, force_help: str = FORCE_HELP
) -> None:
    """``--out``, ``--force`` and ``--quiet``, named the same for every subcommand."""
    parser.add_argument("--out", type=Path, help=f"output folder (default: {default_out})")
    parser.add_argument("--force", action="store_true", help=force_help)
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def add_engine_flag(parser: argparse.ArgumentParser, default: str | None = None) -> None:
    """``--engine python|native``: who runs the loop and the hydrodynamics (the same numbers;
    docs/architecture.md)."""
    shown = default or "the scenario's simulation.engine, native unless it says otherwise"
    parser.add_argument(
        "--engine",
        choices=ENGINES,
        default=default,
        help=f"native: compiled where it can run; python: the plain-Python reference (the "
        f"same numbers; default: {shown})",
    )


def engine_override(engine: str | None, overrides: Sequence[str]) -> list[str]:
    """The ``--set`` list with ``--engine`` as ``simulation.engine=...`` appended; an
    InputError if a ``--set simulation.engine=`` says otherwise."""
    overrides = list(overrides)
    if engine is None:
        return overrides
    for text in overrides:
        key, _, value = text.partition("=")
        if key.strip() == ENGINE_KEY and value.strip().strip("\"'") != engine:
            raise InputError(f"--engine {engine} contradicts --set {text}")
    return [*overrides, f"{ENGINE_KEY}={engine}"]


def columns(rows: Sequence[Sequence[str]], gap: str = "  ") -> str:
    """``rows`` as text columns, each as wide as its widest cell (the last one unpadded)."""
    if not rows:
        return ""
    widths = [max(len(r[i]) for r in rows if i < len(r)) for i in range(max(map(len, rows)))]
    lines = []
    for r in rows:
        cells = [c.ljust(widths[i]) for i, c in enumerate(r[:-1])] + list(r[-1:])
        lines.append(gap.join(cells).rstrip())
    return "\n".join(lines)


def without_rendering() -> None:
    """``MUJOCO_GL=disable`` for this program unless the user set ``MUJOCO_GL``: no
    ``auv-mj`` command renders (the renderer is the Gymnasium environment's, auv_mj.envs), and
    MuJoCo's Python bindings otherwise import their OpenGL platform (glfw and cffi) with
    ``mujoco``, 0.1 to 0.2 s of every run on the project's 2-core machine (docs/performance.md,
    "The whole command"). Set once, first thing: the bindings read it when they are imported,
    and the processes the program starts (sweep workers, the figures' child) inherit it."""
    os.environ.setdefault("MUJOCO_GL", "disable")


def end_program(status: int) -> NoReturn:
    """End the ``auv-mj`` program with ``status`` once the command is done (its outputs final,
    its folder's lock released): stdout and stderr flushed, the exit handlers run (``atexit``:
    Rerun's shutdown, logging, temporary folders, multiprocessing), then ``os._exit``. That
    skips the interpreter's teardown of every module and object a run loaded (MuJoCo, numba,
    Rerun, matplotlib): 0.7 to 1 s of wall time after ``auv-mj run case1`` on the project's
    2-core machine (docs/performance.md). With another non-daemon thread still running, or a
    Rerun writer stuck (:func:`auv_mj.errors.exit_program` ends that case at once), the
    ordinary exit (:func:`auv_mj.errors.exit_program`)."""
    recording = sys.modules.get("auv_mj.viz.recording_writer")
    others = [t for t in threading.enumerate() if t is not threading.main_thread()]
    if any(t.is_alive() and not t.daemon for t in others) or (
        recording is not None and recording.writer_stuck()
    ):
        exit_program(status)
    for s in (signal.SIGINT, signal.SIGTERM):  # the status is decided: a late signal is not
        signal.signal(s, signal.SIG_IGN)  # another one (as exit_program has it)
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    atexit._run_exitfuncs()  # CPython's own exit handlers, as a normal exit runs them
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(status)
